"""The report's figures: reusing figure objects never changes what a figure shows."""

from __future__ import annotations

import os
import signal
import xml.etree.ElementTree as ET

import pytest

from benchrig.plots.jobs import DrawPool
from benchrig.report import build_report
from benchrig.report.figures import FigureMaker
from benchrig.report.text import repeat_text


def test_a_figure_is_the_same_bytes_whatever_was_drawn_before(fixture_logs) -> None:
    pass_run = build_report([fixture_logs["pass"]]).runs[0]
    weak_run = build_report([fixture_logs["weak"]]).runs[0]
    first, second = pass_run.configurations[:2]
    fresh = FigureMaker()
    alone_ramps = fresh.ramps(pass_run, second)
    alone_map = fresh.force_map(second)
    used = FigureMaker()
    for run in (weak_run, pass_run):  # other runs and configurations on the same figures
        for config in run.configurations:
            used.ramps(run, config)
            used.force_map(config)
    assert used.ramps(pass_run, second) == alone_ramps
    assert used.force_map(second) == alone_map
    assert used.ramps(pass_run, first) != alone_ramps  # and the figures do differ by data


def test_the_ramps_figure_shows_every_repeat_on_one_time_line(fixture_logs) -> None:
    run = build_report([fixture_logs["pass"]]).runs[0]
    config = run.configurations[0]
    figure = FigureMaker().ramps(run, config)
    assert figure is not None and figure.media_type == "image/svg+xml"
    assert ET.fromstring(figure.svg).tag == "{http://www.w3.org/2000/svg}svg"
    repeats = [t for t in run.traces if t.configuration == config.name]
    assert len(repeats) >= 2
    for trace in repeats:  # text is drawn as paths, each preceded by a comment with its text
        assert f"<!-- repeat {repeat_text(trace.repeat)} -->".encode() in figure.svg


def test_png_figures_are_pngs(fixture_logs) -> None:
    run = build_report([fixture_logs["pass"]]).runs[0]
    figure = FigureMaker("png").comparison(run)
    assert figure.media_type == "image/png"
    assert figure.svg.startswith(b"\x89PNG\r\n\x1a\n")


def _every_figure(maker: FigureMaker, report) -> list[bytes]:
    figures = []
    for run in report.runs:
        figures.append(maker.comparison(run).svg)
        for config in run.configurations:
            for figure in (maker.ramps(run, config), maker.force_map(config)):
                assert figure is not None
                figures.append(figure.svg)
    return figures + [maker.trend(trend).svg for trend in report.trends]


def test_figures_drawn_by_forked_workers_are_the_bytes_drawn_here(fixture_logs) -> None:
    report = build_report([fixture_logs["pass"]])
    here = _every_figure(FigureMaker(), report)
    pool = DrawPool.start()
    if pool is None:
        pytest.skip("no fork here (one core, or threads in this process)")
    pooled = FigureMaker()
    pooled.prefetch(report, pool)
    assert pool.worker is not None  # drawing while this process goes on
    pooled.comparison(report.runs[0])  # the first figure asked for waits for the worker
    assert pool.worker is None and len(pooled._drawn) == len(here) - 1  # done and reaped
    assert _every_figure(pooled, report) == here
    assert not pooled._drawn  # every figure drawn by the worker was used
    # A worker that dies leaves its figures to be drawn here.
    run = report.runs[0]
    lost = DrawPool.start()
    assert lost is not None and lost.worker is not None
    os.kill(lost.worker.pid, signal.SIGKILL)
    again = FigureMaker()
    again.prefetch(report, lost)
    assert again.comparison(run).svg == here[0] and not again._drawn

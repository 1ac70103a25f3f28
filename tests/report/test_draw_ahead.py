"""Force maps drawn ahead in a forked process are the bytes this process draws, and nothing is
left running after the report."""

from __future__ import annotations

import multiprocessing
import threading

from benchrig.report import build_report
from benchrig.report.figures import FigureMaker
from benchrig.report.render_html import render_html


def test_maps_drawn_ahead_are_the_same_bytes(fixture_logs):
    report = build_report([fixture_logs["pass"]])
    configurations = [c for run in report.runs for c in run.configurations]
    here = FigureMaker()
    expected = [here.force_map(c) for c in configurations]
    assert any(figure is not None for figure in expected)
    with FigureMaker() as ahead:
        ahead.draw_ahead(configurations)
        assert ahead._pool is not None  # the suite's main thread alone: the fork is taken
        found = [ahead.force_map(c) for c in configurations]
    assert found == expected
    assert multiprocessing.active_children() == []
    with FigureMaker() as ahead:
        ahead.draw_ahead(configurations)
        html = render_html(report, ahead)
    assert html == render_html(report, FigureMaker())


def test_no_fork_while_another_thread_runs(fixture_logs):
    report = build_report([fixture_logs["pass"]])
    configurations = [c for run in report.runs for c in run.configurations]
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        with FigureMaker() as maker:
            maker.draw_ahead(configurations)
            assert maker._pool is None
            assert maker.force_map(configurations[0]) == FigureMaker().force_map(configurations[0])
    finally:
        stop.set()
        other.join()

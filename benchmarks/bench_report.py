"""Benchmark of benchrig.report: analysing a run log, writing its four files, the whole command.

Figures (``python benchmarks/run.py --only report``):
- ``report_cli_s``: the whole ``benchrig report LOG --out DIR`` command (interpreter start,
  imports, reading, analysis, figures, files), best of three after one warm-up run, on a
  ``pull_force`` log recorded on the twin by ``benchrig run protocols/pull_force.yaml`` in the
  same benchmark (``--quick``: on ``fixtures/logs/quick_pull_pass.mcap``; the environment
  variable ``BENCHRIG_BENCH_PULL_LOG`` names an existing pull_force log to use instead);
  target <= 1.5 s; ``report_cli_median_s`` beside it; ``report_cli_one_core_s`` the same
  command pinned to one core (best of three, interleaved: its serial path, where no figure
  worker is forked), and ``report_cli_vs_one_core_ratio``; ``load_before``/``load_after``
  the 1-minute load average around them, and ``core_free_runs`` how many of the three
  unpinned commands found another core free just before they started (``benchrig.forked.
  core_free``, as the command asks it: where other processes' tasks take every core, the
  command draws in its own process and its figure is the serial path's);
- ``rebuild_identical``: the three reports written by the command, and the one on one core,
  are byte for byte the same;
- in-process, on the same log: ``read_tables_s`` (``open_log`` and the tables the analysis
  reads: the floor), ``analyse_s`` (``build_report``) and ``write_s`` (rendering the HTML with
  its figures, Markdown, JSON, JUnit and writing them); ``html_bytes``.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from clitime import command_s

from benchrig.forked import core_free
from benchrig.record import open_log
from benchrig.report import build_report, write_report

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "fixtures" / "logs" / "quick_pull_pass.mcap"
TOPICS = (
    "/motor/A/state",
    "/motor/D/state",
    "/scale/sample",
    "/protocol/step",
    "/model/prediction",
)
FILES = ("report.html", "report.md", "report.json", "report.junit.xml")


def _best(repeats: int, work: Any) -> float:
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        work()
        best = min(best, time.perf_counter() - started)
    return best


def _pull_force_log(folder: Path) -> Path:
    """A fresh pull_force log recorded on the twin (about 45 s)."""
    command_s("run", str(ROOT / "protocols" / "pull_force.yaml"), "--yes", "--out", str(folder))
    return next(folder.glob("*/run.mcap"))


def _cli(log: Path, folder: Path) -> dict[str, Any]:
    command_s("report", str(log), "--out", str(folder / "warm"), check=False)
    load_before = os.getloadavg()[0]
    times, serial, free = [], [], 0
    for i in range(3):
        free += core_free()
        times.append(command_s("report", str(log), "--out", str(folder / f"r{i}"), check=False))
        serial.append(
            command_s(
                "report", str(log), "--out", str(folder / "one"), check=False, on_one_core=True
            )
        )
    identical = all(
        (folder / "r0" / name).read_bytes() == (folder / f"r{i}" / name).read_bytes()
        for i in (1, 2)
        for name in FILES
    )
    identical = identical and all(
        (folder / "r0" / name).read_bytes() == (folder / "one" / name).read_bytes()
        for name in FILES
    )
    return {
        "report_cli_s": round(min(times), 3),
        "report_cli_median_s": round(statistics.median(times), 3),
        "report_cli_one_core_s": round(min(serial), 3),
        "report_cli_vs_one_core_ratio": round(min(times) / min(serial), 3),
        "load_before": round(load_before, 2),
        "load_after": round(os.getloadavg()[0], 2),
        "core_free_runs": free,
        "rebuild_identical": identical,
    }


def run(quick: bool = False) -> dict[str, object]:
    repeats = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        named = os.environ.get("BENCHRIG_BENCH_PULL_LOG")
        if named:
            log = Path(named)
        elif quick:
            log = FIXTURE
        else:
            log = _pull_force_log(folder / "runs")
        figures: dict[str, object] = {"report_log": log.name if named or quick else "pull_force"}
        figures["report_log_messages"] = open_log(log).message_count
        figures.update(_cli(log, folder))

        def read() -> None:
            opened = open_log(log)
            for topic in TOPICS:
                opened.table(topic)

        read_s = _best(repeats, read)
        analyse_s = _best(repeats, lambda: build_report([log]))
        report = build_report([log])
        write_s = _best(repeats, lambda: write_report(report, folder / "a"))
        figures.update(
            {
                "read_tables_s": round(read_s, 4),
                "analyse_s": round(analyse_s, 4),
                "analyse_vs_read_ratio": round(analyse_s / read_s, 2),
                "write_s": round(write_s, 3),
                "html_bytes": len((folder / "a" / "report.html").read_bytes()),
            }
        )
    return figures

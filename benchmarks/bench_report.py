"""Benchmark of benchrig.report: analysing a run log and writing its four files.

Figures (``python benchmarks/run.py --only report``), on ``fixtures/logs/quick_pull_pass.mcap``:
- ``read_tables_s``: ``open_log`` and the tables the analysis reads (the floor);
- ``analyse_s``: ``build_report`` (read, windows, predictions, statistics, verdicts) and
  ``analyse_vs_read_ratio`` against that floor;
- ``write_s``: rendering HTML (with its SVG figures), Markdown, JSON, JUnit and writing them;
- ``html_bytes`` and whether a rebuild is byte-identical (``rebuild_identical``).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from benchrig.record import open_log
from benchrig.report import build_report, write_report

LOG = Path(__file__).resolve().parents[1] / "fixtures" / "logs" / "quick_pull_pass.mcap"
TOPICS = (
    "/motor/A/state",
    "/motor/D/state",
    "/scale/sample",
    "/protocol/step",
    "/model/prediction",
)


def _best(repeats: int, work: Any) -> float:
    best = float("inf")
    for _ in range(repeats):
        started = time.perf_counter()
        work()
        best = min(best, time.perf_counter() - started)
    return best


def run(quick: bool = False) -> dict[str, object]:
    repeats = 1 if quick else 3

    def read() -> None:
        log = open_log(LOG)
        for topic in TOPICS:
            log.table(topic)

    read_s = _best(repeats, read)
    analyse_s = _best(repeats, lambda: build_report([LOG]))
    report = build_report([LOG])
    with tempfile.TemporaryDirectory() as tmp:
        write_s = _best(repeats, lambda: write_report(report, Path(tmp) / "a"))
        first = (Path(tmp) / "a" / "report.html").read_bytes()
        write_report(build_report([LOG]), Path(tmp) / "b")
        identical = all(
            (Path(tmp) / "a" / name).read_bytes() == (Path(tmp) / "b" / name).read_bytes()
            for name in ("report.html", "report.md", "report.json", "report.junit.xml")
        )
    return {
        "read_tables_s": round(read_s, 4),
        "analyse_s": round(analyse_s, 4),
        "analyse_vs_read_ratio": round(analyse_s / read_s, 2),
        "write_s": round(write_s, 3),
        "html_bytes": len(first),
        "rebuild_identical": identical,
    }

"""The end-of-run report made by a worker process: the verdicts and the report line on its
output, the same files as the report made in the run's own process, its exit code the report's."""

from __future__ import annotations

import subprocess
from pathlib import Path

from benchrig.cli.report_worker import NO_REPORT, ReportWorker
from benchrig.report import report_logs

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "logs"
FILES = ("report.html", "report.md", "report.json", "report.junit.xml")


def _worker_report(log: Path, out: Path) -> tuple[int | None, str]:
    worker = ReportWorker.spawn(stdout=subprocess.PIPE)
    assert worker is not None
    assert worker.ready(timeout_s=120.0)
    stdout = worker.process.stdout
    assert stdout is not None
    with stdout:
        code = worker.report(log, out)  # a few lines: they fit in the pipe
        return code, stdout.read().decode()


def test_the_worker_writes_the_report_the_run_would(tmp_path: Path):
    log = FIXTURES / "quick_pull_pass.mcap"
    code, printed = _worker_report(log, tmp_path / "worker")
    here = report_logs([log], tmp_path / "here")
    assert code == here.exit_code == 0
    lines = printed.splitlines()
    assert lines[-1] == f"report: {tmp_path / 'worker' / 'report.html'}"
    assert any(line.startswith("baseline\tPASS") for line in lines)
    for name in FILES:
        assert (tmp_path / "worker" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()


def test_a_log_it_cannot_read_is_no_report(tmp_path: Path):
    bad = tmp_path / "run.mcap"
    bad.write_bytes(b"not an mcap file")
    code, printed = _worker_report(bad, tmp_path)
    assert code == NO_REPORT
    assert "report:" not in printed


def test_captured_output_gets_no_worker():
    assert ReportWorker.start() is None  # pytest captures stdout: the run reports itself

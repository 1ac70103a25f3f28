"""The verdicts come before the files: ``report_logs`` hands the judged result to its caller
before drawing the figures (what most of a report's time is), and ``benchrig report`` prints the
summary before its ``report:`` line."""

from __future__ import annotations

import subprocess
import sys

from benchrig.report import ReportResult, report_logs


def test_on_judged_sees_the_verdicts_before_any_file_is_written(fixture_logs, tmp_path):
    seen: list[tuple[ReportResult, list[str]]] = []

    def judged(result: ReportResult) -> None:
        seen.append((result, sorted(p.name for p in tmp_path.iterdir())))

    result = report_logs([fixture_logs["weak"]], tmp_path, on_judged=judged)
    assert len(seen) == 1
    early, files_then = seen[0]
    assert files_then == []  # nothing drawn or written yet
    assert early.rows == result.rows and early.exit_code == result.exit_code == 1
    assert early.paths.html == tmp_path / "report.html" and result.paths.html.is_file()
    assert "FAIL" in {row.verdict for row in early.rows}


def test_report_command_prints_the_summary_then_the_file(fixture_logs, tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "benchrig",
            "report",
            str(fixture_logs["weak"]),
            "-o",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    lines = done.stdout.splitlines()
    assert done.returncode == 1, done.stderr
    verdict = next(i for i, line in enumerate(lines) if line.startswith("FAIL"))
    files = next(i for i, line in enumerate(lines) if line.startswith("report: "))
    assert verdict < files == len(lines) - 1
    assert lines[files] == f"report: {tmp_path / 'report.html'}"

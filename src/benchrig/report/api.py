"""Entry points: build a report from logs, write it, and the one ``benchrig run`` calls."""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from benchrig.errors import InputError
from benchrig.plots.jobs import DrawPool
from benchrig.report.analysis import analyse_run
from benchrig.report.figures import FigureMaker
from benchrig.report.results import Outcome, Report
from benchrig.report.source import read_run
from benchrig.report.text import check_value, force, percent
from benchrig.report.trend import trends
from benchrig.report.writer import ReportPaths, report_paths, write_report


def _labels(paths: Sequence[Path]) -> list[str]:
    """The file name of each log, with its folder where two logs share a name."""
    names = Counter(p.name for p in paths)
    labels = [p.name if names[p.name] == 1 else f"{p.parent.name}/{p.name}" for p in paths]
    seen: Counter[str] = Counter()
    out = []
    for label in labels:
        seen[label] += 1
        out.append(label if seen[label] == 1 else f"{label} ({seen[label]})")
    return out


def build_report(log_paths: Sequence[str | os.PathLike[str]]) -> Report:
    """Analyse every log (``LogError`` for one that cannot be read) and the trends across them."""
    if not log_paths:
        raise InputError("no log given: name one or more .mcap run logs")
    paths = [Path(p) for p in log_paths]
    runs = tuple(
        analyse_run(read_run(path), label)
        for path, label in zip(paths, _labels(paths), strict=True)
    )
    return Report(runs, trends(runs))


@dataclass(frozen=True)
class SummaryRow:
    """One line of the console summary."""

    run: str
    configuration: str
    verdict: str
    measured: str  # mean ± 95 % interval
    predicted: str  # mean ± U_p (expanded)
    difference: str  # and E_n
    tolerance: str  # the largest difference the rule accepts


@dataclass(frozen=True)
class CheckRow:
    """One walking check of the console summary."""

    run: str
    configuration: str
    check: str
    verdict: str
    measured: str
    limit: str


def check_rows(report: Report) -> tuple[CheckRow, ...]:
    """The checks beside the pull test's comparison (which has a row of its own), as text."""
    return tuple(
        CheckRow(
            run.label,
            c.title,
            check.name,
            check.verdict.value,
            check_value(check.measured, check.unit),
            check_value(check.limit, check.unit, check.bound),
        )
        for run in report.runs
        for c in run.configurations
        for check in c.checks
        if check.name != "force"
    )


@dataclass(frozen=True)
class ReportResult:
    """What a caller needs after writing a report: outcome, exit code, files, console rows."""

    outcome: Outcome
    exit_code: int
    paths: ReportPaths
    rows: tuple[SummaryRow, ...]
    report: Report

    @property
    def check_rows(self) -> tuple[CheckRow, ...]:
        """The walking checks, one row each."""
        return check_rows(self.report)

    @property
    def failed_configurations(self) -> tuple[str, ...]:
        """Names of the configurations that FAILed (every run)."""
        return tuple(
            c.name for run in self.report.runs for c in run.configurations if c.verdict.failed
        )


def summary_rows(report: Report) -> tuple[SummaryRow, ...]:
    """One row per run and configuration, formatted for a console table."""
    rows = []
    for run in report.runs:
        for c in run.configurations:
            measured = force(c.measured.mean)
            if c.measured.half_width is not None:
                measured = f"{c.measured.mean:.1f} ± {c.measured.half_width:.1f} N"
            predicted = force(c.predicted.mean)
            found = c.comparison.prediction
            if c.predicted.mean is not None and found is not None:
                predicted = f"{c.predicted.mean:.1f} ± {found.U_n:.1f} N"
            difference = force(c.difference_n)
            if c.difference_n is not None:
                difference = f"{c.difference_n:+.1f} N ({percent(c.relative_error)})"
            if c.comparison.en is not None and math.isfinite(c.comparison.en):
                difference += f", E_n {c.comparison.en:+.2f}"
            rows.append(
                SummaryRow(
                    run.label,
                    c.title,
                    c.verdict.value,
                    measured,
                    predicted,
                    difference,
                    force(c.allowed_n),
                )
            )
    return tuple(rows)


#: Called with the judged report before its files are drawn and written (to print verdicts).
OnJudged = Callable[[ReportResult], None]


def report_logs(
    log_paths: Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str] | None = None,
    *,
    on_judged: OnJudged | None = None,
    pool: DrawPool | None = None,
) -> ReportResult:
    """Build the report of ``log_paths`` and write it to ``out_dir`` (default: the folder of the
    first log). Raises ``LogError``/``InputError`` (exit code 2) for an unreadable log.

    ``on_judged`` sees the result as soon as every verdict is known, before the figures are
    drawn and the files written (most of the time a report takes): the summary comes first.
    ``pool`` draws the figures on other cores (``FigureMaker.prefetch``); it is closed here."""
    try:
        return _report_logs(log_paths, out_dir, on_judged, pool)
    finally:
        if pool is not None:
            pool.close()


def _report_logs(
    log_paths: Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str] | None,
    on_judged: OnJudged | None,
    pool: DrawPool | None,
) -> ReportResult:
    report = build_report(log_paths)
    maker = FigureMaker()
    if pool is not None:
        maker.prefetch(report, pool)  # drawn on the other cores from now on
    folder = Path(out_dir) if out_dir is not None else Path(log_paths[0]).parent
    result = ReportResult(
        report.outcome, report.exit_code, report_paths(folder), summary_rows(report), report
    )
    if on_judged is not None:
        on_judged(result)
    write_report(report, folder, maker)
    return result


def report_for_run(
    log_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str] | None = None,
    *,
    on_judged: OnJudged | None = None,
    pool: DrawPool | None = None,
) -> ReportResult:
    """The report ``benchrig run`` writes at the end of a run, from the log it has just closed
    (byte-identical to ``benchrig report LOG`` on the same log)."""
    return report_logs([log_path], out_dir, on_judged=on_judged, pool=pool)

"""`benchrig report LOG... [--out DIR]`: judge run logs against the model, write the report.

Thin: the work is in ``benchrig.report`` (imported inside the command so ``benchrig --help``
stays fast). Exit code 0 when every expectation passes, 1 when one fails or a run did not
complete, 2 for a log that cannot be read (``LogError`` mapped by ``benchrig.cli.main``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from benchrig.cli.output import (
    console,
    err_console,
    print_json,
    print_table,
    say,
    skip_teardown,
    warn,
)

if TYPE_CHECKING:
    from benchrig.report import ReportResult, RunReport

_LOGS_ARG = typer.Argument(
    ..., help="Run logs (.mcap); several give a trend.", show_default=False, metavar="LOG..."
)
_OUT_OPT = typer.Option(
    None,
    "--out",
    "-o",
    help="Folder for the report files; default: the first log's folder.",
    metavar="DIR",
)
_JSON_OPT = typer.Option(
    False,
    "--json",
    help="Print the outcome, the files and the report (report.json) as JSON; the summary "
    "goes to stderr.",
)

_COLOURS = {
    "PASS": "green",
    "MARGINAL": "yellow",
    "FAIL": "red",
    "SKIPPED": "dim",
    "ABORTED": "magenta",
    "pass": "green",
    "fail": "red",
    "aborted": "magenta",
    "not_judged": "dim",
}


def register(app: typer.Typer) -> None:
    """Add `report` to the root app."""
    app.command("report")(report_cmd)


def _summary_table(result: ReportResult, several: bool) -> Table:
    """One row per run and configuration (the run column only for several runs)."""
    table = Table(title="report", title_justify="left")
    if several:
        table.add_column("run")
    for name, justify in (
        ("configuration", "left"),
        ("verdict", "left"),
        ("measured", "right"),
        ("predicted", "right"),
        ("difference", "right"),
        ("allowed", "right"),
    ):
        table.add_column(name, justify=justify)  # type: ignore[arg-type]
    for row in result.rows:
        cells = [
            escape(row.configuration),
            f"[{_COLOURS.get(row.verdict, 'white')}]{row.verdict}[/]",
            row.measured,
            row.predicted,
            row.difference,
            row.tolerance,
        ]
        table.add_row(*([escape(row.run)] if several else []), *cells)
    return table


def _checks_table(result: ReportResult, several: bool) -> Table | None:
    """One row per walking check (the pull test's ``force`` is the summary's row)."""
    rows = result.check_rows
    if not rows:
        return None
    table = Table(title="checks", title_justify="left")
    names = ("run",) * several + ("configuration", "check", "verdict", "measured", "limit")
    for name in names:
        table.add_column(name, justify="right" if name in ("measured", "limit") else "left")
    for row in rows:
        cells = [
            escape(row.configuration),
            escape(row.check),
            f"[{_COLOURS.get(row.verdict, 'white')}]{row.verdict}[/]",
            escape(row.measured),
            escape(row.limit),
        ]
        table.add_row(*([escape(row.run)] if several else []), *cells)
    return table


def _print_run_notes(run: RunReport, several: bool, out: Console, run_notes: bool) -> None:
    """How a run ended when it did not complete (``run_notes``: not when ``benchrig run`` has
    just said so), and its warnings (on stderr)."""
    if run_notes and run.run_outcome != "completed":
        prefix = f"{escape(run.label)}: " if several else ""
        say(f"[magenta]{prefix}run {escape(run.run_outcome)}[/]: {escape(run.run_reason)}", to=out)
    for warning in (*run.integrity, *run.warnings):
        warn(warning)


def print_files(result: ReportResult, out: Console = console) -> None:
    """Where the report's HTML is (once it is written)."""
    say(f"report: {escape(str(result.paths.html))}", to=out)


def print_verdicts(result: ReportResult, out: Console = console, run_notes: bool = True) -> None:
    """The summary's rows, notes and outcome: all known before the report's files are drawn."""
    several = len(result.report.runs) > 1
    print_table(_summary_table(result, several), to=out)
    checks = _checks_table(result, several)
    if checks is not None:
        print_table(checks, to=out)
    for run in result.report.runs:
        _print_run_notes(run, several, out, run_notes)
    outcome = result.outcome
    line = f"[bold {_COLOURS[outcome.value]}]{outcome.word}[/]"
    failed = result.failed_configurations
    if failed:
        line += f": configurations failed: {escape(', '.join(dict.fromkeys(failed)))}"
    say(line, to=out)


def report_json(result: ReportResult) -> dict[str, Any]:
    """The outcome, exit code and files of a written report, and the report itself (the
    document of its ``report.json``, read back: one source for both)."""
    paths = result.paths
    return {
        "outcome": result.outcome.value,
        "exit_code": result.exit_code,
        "failed_configurations": list(dict.fromkeys(result.failed_configurations)),
        "files": {
            "html": str(paths.html),
            "markdown": str(paths.markdown),
            "json": str(paths.json),
            "junit": str(paths.junit),
        },
        "report": json.loads(paths.json.read_text(encoding="utf-8")),
    }


def report_cmd(
    logs: list[Path] = _LOGS_ARG, out: Path | None = _OUT_OPT, as_json: bool = _JSON_OPT
) -> None:
    """Judge run logs against the model; write HTML, Markdown, JSON and JUnit XML."""
    from benchrig.forked import core_free
    from benchrig.plots.jobs import DrawPool

    # Its worker loads matplotlib while the logs are read and judged (on a free core only).
    pool = DrawPool.start() if core_free() else None
    from benchrig.report import report_logs

    shown = err_console if as_json else console
    result = report_logs(
        logs, out, on_judged=lambda judged: print_verdicts(judged, shown), pool=pool
    )
    print_files(result, shown)
    if as_json:
        print_json(report_json(result))
    skip_teardown()  # the files are written and closed
    raise typer.Exit(result.exit_code)

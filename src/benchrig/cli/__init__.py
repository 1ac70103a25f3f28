"""The `benchrig` command line: thin typer commands; the only place that prints and exits.

Each command module registers itself on ``app``; heavy libraries are imported inside the
commands, so ``benchrig --help`` stays fast. One handler maps errors to a message and an exit
code: 0 pass, 1 report failed, 2 bad input (nothing moved), 3 aborted by a fault, 130 interrupted.
"""

from __future__ import annotations

from collections.abc import Sequence

import typer

from benchrig import __version__
from benchrig.cli import can_cmd, log_cmd, report_cmd, run_cmd, sim_cmd
from benchrig.cli.output import fail
from benchrig.errors import BenchrigError

app = typer.Typer(
    name="benchrig",
    help="Test-bench orchestration and data logging for the five-bar robotic leg.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"benchrig {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Test-bench orchestration and data logging for the five-bar robotic leg."""


for _module in (run_cmd, log_cmd, report_cmd, sim_cmd, can_cmd):
    _module.register(app)


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the console script: run the app and turn its outcome into an exit code.

    Commands end with ``typer.Exit(code)``; usage errors exit 2 (click's convention); a
    ``BenchrigError`` becomes one ``error:`` line and its own exit code.
    """
    try:
        app(args=list(argv) if argv is not None else None, prog_name="benchrig")
    except BenchrigError as err:
        fail(str(err), err.exit_code)
    except KeyboardInterrupt:
        fail("interrupted", 130)

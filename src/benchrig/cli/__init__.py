"""The `benchrig` command line: thin typer commands; the only place that prints and exits.

Each command module registers itself on ``app``; heavy libraries are imported inside the
commands, so ``benchrig --help`` stays fast. One handler maps errors to a message and an exit
code: 0 pass, 1 report failed, 2 bad input (nothing moved), 3 aborted by a fault, 130 interrupted.
"""

from __future__ import annotations

import inspect
import logging
import os
import sys
from collections.abc import Sequence
from typing import Any

import typer

from benchrig import __version__
from benchrig.cli import calibrate, can_cmd, log_cmd, report_cmd, run_cmd, schema_cmd, sim_cmd
from benchrig.cli.output import PipeSafeStream, fail, route_library_logs, teardown_skippable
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


for _module in (run_cmd, log_cmd, report_cmd, calibrate, sim_cmd, can_cmd, schema_cmd):
    _module.register(app)


def _no_type(ctx: object) -> None:
    return None


def _tidy_help(command: Any) -> Any:
    """Help in the words of the command line, not Python's (``<bool>``, ``<list[str]>``), and
    docstrings as paragraphs (their line breaks joined): a flag shows no value, an option its
    value as one upper-case word unless it names its own metavar (``FILE``, ``K=V`` ...), an
    argument its upper-case name and no type."""
    if command.help:
        # A docstring's line breaks are not the help's: paragraphs stay, lines join.
        text = inspect.cleandoc(command.help)
        command.help = "\n\n".join(" ".join(p.split()) for p in text.split("\n\n"))
    for param in command.params:
        if param.param_type_name == "argument":
            param.display_type_rich = _no_type
        if param.metavar is not None:
            continue
        if getattr(param, "is_flag", False):
            param.metavar = ""
        elif param.name:
            param.metavar = param.name.upper()
    help_option = command.get_help_option

    def quiet_help_option(ctx: Any) -> Any:
        option = help_option(ctx)
        if option is not None:
            option.metavar = ""
        return option

    command.get_help_option = quiet_help_option
    for sub in getattr(command, "commands", {}).values():
        _tidy_help(sub)
    return command


def command() -> Any:
    """The click command of the app, its help tidied (also what the tests call)."""
    return _tidy_help(typer.main.get_command(app))


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the console script: run the app and turn its outcome into an exit code.

    Commands end with ``typer.Exit(code)``; usage errors exit 2 (click's convention); a
    ``BenchrigError`` becomes one ``error:`` line and its own exit code. stdout survives a
    reader that goes away (``| head``), and the library's warnings reach stderr as
    ``warning:`` lines. A command that leaves nothing open (``report``) may end the process
    without the interpreter's teardown of its libraries (a third of a second).
    """
    stdout = sys.stdout
    sys.stdout = PipeSafeStream(stdout)
    handler = route_library_logs()
    try:
        command().main(args=list(argv) if argv is not None else None, prog_name="benchrig")
    except BenchrigError as err:
        fail(str(err), err.exit_code)
    except KeyboardInterrupt:
        fail("interrupted", 130)
    except SystemExit as done:
        if argv is None and teardown_skippable():
            code = done.code if isinstance(done.code, int) else int(done.code is not None)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        raise
    finally:
        logging.getLogger("benchrig").removeHandler(handler)
        sys.stdout.flush()
        sys.stdout = stdout

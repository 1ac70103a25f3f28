"""Printing helpers shared by the commands: one console per stream, one error format.

Results go to stdout, warnings, progress and errors to stderr. When stdout is not a terminal
(a pipe, a file, CI) nothing is wrapped or cut: lines are printed whole and tables as
tab-separated values (a ``# title`` line, a header, one line per row), so scripts and other
tools read full values, never an ellipsis.
"""

from __future__ import annotations

import json
import logging
import os
import sys
from typing import IO, Any, NoReturn

from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text


class BenchConsole(Console):
    """A rich console that, when its stream is not a terminal, prints lines whole (no
    wrapping) and tables as TSV (:func:`table_lines`); in a terminal it is rich's."""

    def print(self, *objects: Any, **kwargs: Any) -> None:
        """Rich's ``print``; without a terminal: no wrapping, tables as TSV."""
        if self.is_terminal:
            super().print(*objects, **kwargs)
            return
        if kwargs.get("soft_wrap") is None:
            kwargs["soft_wrap"] = True
        pending: list[Any] = []
        for item in objects:
            if isinstance(item, Table):
                if pending:
                    super().print(*pending, **kwargs)
                    pending = []
                self._write_lines(table_lines(item))
            else:
                pending.append(item)
        if pending or not objects:
            super().print(*pending, **kwargs)

    def _write_lines(self, lines: list[str]) -> None:
        stream = self.file
        stream.write("".join(line + "\n" for line in lines))
        stream.flush()


console = BenchConsole(highlight=False)
err_console = BenchConsole(stderr=True, highlight=False)


_SKIP_TEARDOWN: list[bool] = []


def skip_teardown() -> None:
    """This command has closed all it opened: the console script may end the process without
    the interpreter's teardown (of pandas, matplotlib ...), which only frees memory."""
    _SKIP_TEARDOWN.append(True)


def teardown_skippable() -> bool:
    """A command asked for :func:`skip_teardown`."""
    return bool(_SKIP_TEARDOWN)


def fail(message: str, exit_code: int = 2) -> NoReturn:
    """Print one clear error line (more lines if the error lists several problems) and exit."""
    err_console.print(f"[bold red]error:[/] {escape(message)}", markup=True, soft_wrap=True)
    sys.exit(exit_code)


def warn(message: str) -> None:
    """A ``warning:`` line on stderr (plain text, never wrapped)."""
    err_console.print(f"[yellow]warning:[/] {escape(message)}", soft_wrap=True)


def say(message: str, *, to: Console | None = None) -> None:
    """One line of rich markup for people, never cut (wrapped only in a terminal)."""
    (to or console).print(message)


def print_json(payload: Any) -> None:
    """Machine-readable output on stdout, nothing else on the line."""
    sys.stdout.write(json.dumps(payload, indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()


def plural(count: int, word: str, many: str | None = None) -> str:
    """``1 row``, ``2 rows``, ``0 rows`` (``many``: an irregular plural)."""
    return f"{count} {word if count == 1 else (many or word + 's')}"


def _plain(cell: Any) -> str:
    """A table cell as plain text: markup removed, tabs and newlines made spaces."""
    if isinstance(cell, Text):
        text = cell.plain
    elif isinstance(cell, str):
        text = Text.from_markup(cell).plain
    else:
        text = str(cell)
    return " ".join(text.replace("\t", " ").split())


def table_lines(table: Table) -> list[str]:
    """A rich table as TSV lines: ``# title``, the header (if shown), the rows, ``# caption``."""
    lines: list[str] = []
    if table.title:
        lines.append(f"# {_plain(table.title)}")
    columns = [list(column.cells) for column in table.columns]
    if table.show_header:
        lines.append("\t".join(_plain(column.header) for column in table.columns))
    for row in zip(*columns, strict=True):
        lines.append("\t".join(_plain(cell) for cell in row))
    if table.caption:
        lines.append(f"# {_plain(table.caption)}")
    return lines


def print_table(table: Table, *, to: Console | None = None) -> None:
    """A table for people in a terminal; TSV, full values, when the output is not a terminal."""
    (to or console).print(table)


class PipeSafeStream:
    """stdout that survives the reader going away (``benchrig ... | head -1``).

    The first write to a closed pipe points the file descriptor at /dev/null and drops the
    rest: the command finishes (a run goes on to its safe end and its log) and exits with its
    own code instead of a traceback or exit 1.
    """

    def __init__(self, stream: IO[str]) -> None:
        self._stream = stream
        self.broken = False

    @property
    def wrapped(self) -> IO[str]:
        """The stream written to."""
        return self._stream

    def write(self, text: str) -> int:
        """Write ``text``, or drop it once the reader is gone."""
        if self.broken:
            return len(text)
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._detach()
            return len(text)

    def flush(self) -> None:
        """Flush, unless the reader is gone."""
        if self.broken:
            return
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._detach()

    def _detach(self) -> None:
        self.broken = True
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError):  # no real descriptor (a test's capture): nothing to do
            pass

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


class _ConsoleHandler(logging.Handler):
    """Library log records (warnings and worse) as ``warning:`` / ``error:`` lines on stderr."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            level = "warning" if record.levelno < logging.ERROR else "error"
            colour = "yellow" if level == "warning" else "bold red"
            text = record.getMessage()
            if record.exc_info and record.exc_info[1] is not None:
                text += f" ({type(record.exc_info[1]).__name__}: {record.exc_info[1]})"
            err_console.print(f"[{colour}]{level}:[/] {escape(text)}", soft_wrap=True)
        except Exception:  # a log line must never break the command
            self.handleError(record)


def route_library_logs() -> logging.Handler:
    """Send the library's log records (WARNING and up) to stderr in the CLI's format; returns
    the handler so it can be removed again."""
    handler = _ConsoleHandler(logging.WARNING)
    logger = logging.getLogger("benchrig")
    logger.addHandler(handler)
    return handler

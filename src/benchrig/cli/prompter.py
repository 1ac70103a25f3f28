"""The person at the terminal during `benchrig run`: prompts printed, answers read line by line.

A confirmation takes Enter or ``y``; anything else is asked again. A reading is returned as
typed (the runner parses it and asks again with the reason); while rehearsing on the twin the
scale's display is shown with it, and Enter on its own looks at the display again. While
waiting, the prompter polls the prompt: a fault of the command stream ends the wait (the run
aborts), news such as the hold limit are printed at once. Ctrl-C raises as anywhere else; the
end of the input (a closed terminal, piped answers run out) ends the run as an interrupt.
"""

from __future__ import annotations

import os
import select
import sys
from dataclasses import dataclass, field

from rich.console import Console
from rich.text import Text

from benchrig.cli.progress import RunProgress
from benchrig.errors import RunInterrupted
from benchrig.runner.operator import Answer, Operator, Prompt

#: How often a waiting prompt looks at the run (faults, notices), s.
POLL_S = 0.05
#: Answers that confirm (case-insensitive); Enter on its own confirms too.
CONFIRMING = ("", "y", "yes")


@dataclass
class LineReader:
    """Lines from a file descriptor without blocking longer than asked (``select``), so a
    waiting prompt can look at the run in between; its own buffer, so piped input that holds
    several lines is read one line at a time."""

    fd: int
    _buffer: bytearray = field(default_factory=bytearray)
    _ended: bool = False

    def readline(self, timeout_s: float) -> str | None:
        """The next line (without its newline); None if none came within ``timeout_s``;
        ``EOFError`` once the input has ended."""
        while True:
            line = self._take()
            if line is not None:
                return line
            if self._ended:
                raise EOFError("the input ended")
            readable, _, _ = select.select([self.fd], [], [], timeout_s)
            if not readable:
                return None
            chunk = os.read(self.fd, 4096)
            if not chunk:
                self._ended = True
                if self._buffer:  # a last line without its newline
                    self._buffer.extend(b"\n")
            self._buffer.extend(chunk)

    def _take(self) -> str | None:
        newline = self._buffer.find(b"\n")
        if newline < 0:
            return None
        line = bytes(self._buffer[:newline])
        del self._buffer[: newline + 1]
        return line.decode("utf-8", errors="replace").rstrip("\r")


class TerminalOperator:
    """A person at this terminal (the live progress display pauses while they are asked)."""

    answered_by = "operator"

    def __init__(
        self, console: Console, progress: RunProgress | None = None, fd: int | None = None
    ) -> None:
        self.console = console
        self.progress = progress
        self.fd = fd
        self._reader: LineReader | None = None

    @property
    def reader(self) -> LineReader:
        """The reader of standard input (opened on the first prompt)."""
        if self._reader is None:
            try:
                fd = sys.stdin.fileno() if self.fd is None else self.fd
            except (OSError, ValueError, AttributeError) as err:
                raise RunInterrupted(
                    f"nobody to answer a prompt: no standard input ({err})"
                ) from err
            self._reader = LineReader(fd)
        return self._reader

    def ask(self, prompt: Prompt) -> Answer:
        """Show ``prompt`` and wait for an answer that fits what it expects."""
        if self.progress is not None:
            self.progress.pause()
        try:
            self._show(prompt)
            return Answer(self._wait(prompt), self.answered_by)
        finally:
            if self.progress is not None:
                self.progress.resume()

    def _show(self, prompt: Prompt) -> None:
        first, _, rest = prompt.text.partition("\n")
        self.console.print(Text(first, style="bold yellow"))
        if rest:
            self.console.print(Text(rest))
        self._display(prompt)
        self._marker()

    def _display(self, prompt: Prompt) -> None:
        if prompt.display is not None:
            self.console.print(
                Text("scale display (twin): ", style="cyan")
                + Text(prompt.display(), style="bold")
                + Text("   [Enter on its own: look again]", style="dim")
            )

    def _marker(self) -> None:
        self.console.print(Text("> ", style="bold"), end="")
        self.console.file.flush()

    def _wait(self, prompt: Prompt) -> str:
        while True:
            line = self._line(prompt)
            answer = line.strip()
            if prompt.expects == "confirm":
                if answer.lower() in CONFIRMING:
                    return answer or "y"
                self._say(f"{answer!r}: press Enter or type y once done (Ctrl-C stops the run)")
            elif answer == "" and prompt.display is not None:
                self._display(prompt)
            elif answer == "":
                self._say("nothing typed: type the value the display shows, 'undo' or 'skip'")
            else:
                return answer
            self._marker()

    def _line(self, prompt: Prompt) -> str:
        """The next line typed, looking at the run meanwhile."""
        while True:
            prompt.check()
            for notice in prompt.notices.take():
                self.console.print()
                self._say(notice)
                self._marker()
            try:
                line = self.reader.readline(POLL_S)
            except EOFError:
                self.console.print()
                raise RunInterrupted(
                    "the terminal's input ended at a prompt: nobody to answer it"
                ) from None
            if line is not None:
                return line

    def _say(self, text: str) -> None:
        self.console.print(Text("! " + text, style="bold red"))


class YesOperator:
    """``--yes``: every confirmation answered yes; readings still go to ``readings`` (a person:
    ``--yes`` never types a number)."""

    answered_by = "--yes"

    def __init__(self, console: Console, readings: Operator) -> None:
        self.console = console
        self.readings = readings

    def ask(self, prompt: Prompt) -> Answer:
        """``yes`` to a confirmation; a reading asked of ``readings``."""
        if prompt.expects == "reading":
            return self.readings.ask(prompt)
        first = prompt.text.partition("\n")[0]
        self.console.print(Text(f"operator (--yes): {first} -> yes", style="dim"))
        return Answer("yes", self.answered_by)

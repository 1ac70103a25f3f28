"""CAN log files as python-can messages: candump, Vector ASC, BLF, PEAK TRC, python-can CSV and
SQLite, read by python-can's own readers.

Two things the readers do not do are done here. A line that does not parse is an
``InputError`` naming the file and the line number (the text readers read through
:class:`NumberedLines`). Timestamps are seconds since the UNIX epoch wherever the file says when
it was recorded: candump, BLF, TRC, CSV and SQLite store absolute times; an ASC file's times are
offsets from its ``date`` (or ``Begin Triggerblock``) line, which python-can reads as local time
of this machine, to the millisecond, and an ASC file without a date keeps its offsets from the
start of the measurement. Vector's ``timestamps relative`` (each time since the previous event)
is summed into offsets first. candump's raw-DLC suffix (``123#1122334455667788_9``, CAN
controllers in len8_dlc mode) is kept as the frame's DLC, so the frame classifier sees a DLC that
disagrees with its payload.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import can

from benchrig.errors import InputError

#: File suffix -> what the file is (for messages); text formats are read line by line.
FORMATS: dict[str, str] = {
    ".log": "candump -l/-L",
    ".asc": "Vector ASC",
    ".blf": "Vector BLF",
    ".trc": "PEAK TRC",
    ".csv": "python-can CSV",
    ".db": "python-can SQLite",
}
_TEXT = (".log", ".asc", ".trc", ".csv")
#: ``(time) iface ID#DATA_X``: candump's raw DLC of a classic frame with 8 bytes (len8_dlc).
_LEN8_DLC = re.compile(r"^(\s*\(\S+\)\s+\S+\s+[0-9A-Fa-f]+#[0-9A-Fa-f]{16})_([0-9A-Fa-f])(\s.*)?$")
_ASC_BASE = re.compile(r"^\s*base\s+(hex|dec)\s+timestamps\s+(absolute|relative)", re.IGNORECASE)
_ASC_DATE = re.compile(r"^\s*(date|begin\s+triggerblock)\s+\w+", re.IGNORECASE)
#: Lines of an ASC header looked at for its date and timestamp mode.
_ASC_HEADER_LINES = 20


class NumberedLines:
    """A text file that knows which line was read last, so that a parse error names it.

    ``candump`` lines with a raw-DLC suffix are passed on without it, the DLC kept in
    ``len8_dlc`` until the next line.
    """

    def __init__(self, file: TextIO, candump: bool = False) -> None:
        self._file = file
        self._candump = candump
        self.line_number = 0
        self.line = ""
        self.len8_dlc: int | None = None

    def __iter__(self) -> NumberedLines:
        return self

    def __next__(self) -> str:
        self.line_number += 1
        try:
            self.line = next(self._file)
        except StopIteration:
            self.line_number -= 1
            raise
        self.len8_dlc = None
        if self._candump and "_" in self.line:
            match = _LEN8_DLC.match(self.line.rstrip("\r\n"))
            if match:
                self.len8_dlc = int(match.group(2), 16)
                return match.group(1) + (match.group(3) or "") + "\n"
        return self.line

    def readline(self) -> str:
        """The next line, or "" at the end (as a text file)."""
        try:
            return next(self)
        except StopIteration:
            return ""

    @property
    def closed(self) -> bool:
        """True once closed."""
        return self._file.closed

    def close(self) -> None:
        """Close the file."""
        self._file.close()


@dataclass(frozen=True)
class AscHeader:
    """What an ASC file's header says about its times."""

    dated: bool
    relative: bool


def asc_header(path: Path) -> AscHeader:
    """Whether an ASC file names its start date, and whether its times are deltas."""
    dated = relative = False
    with path.open(encoding="utf-8", errors="replace") as handle:
        for _, line in zip(range(_ASC_HEADER_LINES), handle, strict=False):
            if _ASC_DATE.match(line):
                dated = True
            match = _ASC_BASE.match(line)
            if match:
                relative = match.group(2).lower() == "relative"
    return AscHeader(dated, relative)


def _open(path: Path, suffix: str) -> tuple[Any, NumberedLines | None, AscHeader | None]:
    """python-can's reader of a file, the numbered lines it reads and an ASC file's header."""
    if suffix == ".blf":
        return can.BLFReader(path), None, None
    if suffix == ".db":
        return can.SqliteReader(path), None, None
    header = asc_header(path) if suffix == ".asc" else None
    lines = NumberedLines(path.open(encoding="utf-8", errors="strict"), candump=suffix == ".log")
    try:
        if header is not None:
            return can.ASCReader(lines, relative_timestamp=not header.dated), lines, header  # type: ignore[arg-type]
        if suffix == ".trc":
            return can.TRCReader(lines), lines, None  # type: ignore[arg-type]
        if suffix == ".csv":
            return can.CSVReader(lines), lines, None  # type: ignore[arg-type]
        return can.CanutilsLogReader(lines), lines, None  # type: ignore[arg-type]
    except BaseException:
        lines.close()
        raise


def _malformed(path: Path, lines: NumberedLines | None, suffix: str, err: Exception) -> InputError:
    if lines is not None and lines.line_number > 0:
        text = lines.line.rstrip("\r\n")
        return InputError(f"{path}:{lines.line_number}: malformed {suffix} line {text!r}: {err}")
    return InputError(f"{path}: malformed {suffix} log: {err}")


def read_can_log(path: Path) -> Iterator[can.Message]:
    """The frames of a CAN log file (its format by suffix, :data:`FORMATS`); an unreadable file
    or a line that does not parse is an ``InputError`` naming the file and the line number."""
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        known = ", ".join(f"{s} ({what})" for s, what in FORMATS.items())
        raise InputError(f"{path}: unknown log format {suffix!r}; use {known}")
    try:
        reader, lines, header = _open(path, suffix)
    except Exception as err:  # python-can raises assorted types for bad files
        raise InputError(f"{path}: cannot read as {suffix} log: {err}") from err
    summed = 0.0
    with reader:
        frames = iter(reader)
        while True:
            try:
                msg = next(frames)
            except StopIteration:
                return
            except Exception as err:  # the parsers raise ValueError, IndexError, their own
                raise _malformed(path, lines, suffix, err) from err
            if lines is not None and lines.len8_dlc is not None:
                msg.dlc = lines.len8_dlc
            if header is not None and header.relative:
                start = float(reader.start_time)
                summed += msg.timestamp - start
                msg.timestamp = start + summed
            yield msg

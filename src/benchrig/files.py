"""Files written whole or not at all, with the permissions the user's umask gives.

``tempfile.mkstemp`` creates 0600 files, and ``os.replace`` keeps that mode: outputs people
share (tables, reports, plots, recovered logs) would be private to their writer. Here the
temporary file is created like any other (mode 0666 less the process umask), filled, flushed
to disk and renamed over the target. A leaf module: it imports nothing of benchrig.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


def temporary_beside(path: Path) -> Path:
    """A new, empty file in ``path``'s folder (hidden name), created with the umask's mode."""
    folder = path.parent
    while True:
        candidate = folder / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(candidate, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return candidate


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """``with replacing(target) as temp:`` write ``temp``; on success it becomes ``target``
    (synced to disk first), on any error it is removed and ``target`` is left as it was."""
    temp = temporary_beside(path)
    try:
        yield temp
        with temp.open("rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(temp, path)
    finally:
        temp.unlink(missing_ok=True)


def write_atomic(path: Path, data: bytes) -> None:
    """``data`` to ``path``: readers see the old file or the new one, whole."""
    with replacing(path) as temp:
        temp.write_bytes(data)


def write_stream_atomic(path: Path, write: Callable[[BinaryIO], None]) -> None:
    """``write(stream)`` fills ``path`` through an open binary stream, atomically."""
    with replacing(path) as temp, temp.open("wb") as stream:
        write(stream)
        stream.flush()

"""Salvage past damage: what a damaged record costs, and where the next readable chunk starts.

Without salvage every problem raises ``CorruptLog``. With it, a problem is noted in words, a
damaged chunk is recorded as such (its messages are lost, nothing else is), and after damage to
the framing itself the reader resumes at the next record that reads as a chunk with a good CRC:
the stock ``mcap`` reader stops at the first bad record instead.
"""

from __future__ import annotations

from dataclasses import dataclass

from benchrig.errors import CorruptLog
from benchrig.record.chunks import chunk_records
from benchrig.record.framing import (
    CHUNK_HEAD,
    OP_CHUNK,
    RECORD_PREFIX,
    U64,
    ChunkRecord,
    Cursor,
    read_chunk,
)

_SMALLEST_CHUNK_BODY = CHUNK_HEAD.size + 12  # the head, an empty compression name and size


@dataclass(frozen=True)
class ChunkInfo:
    """Where a chunk is, what it spans and whether it was read."""

    offset: int
    record_bytes: int
    start_ns: int
    end_ns: int
    messages: int
    uncompressed_bytes: int
    ok: bool
    problem: str | None = None


def next_chunk(data: bytes, pos: int) -> int:
    """The offset of the next record at or after ``pos`` that reads as a chunk with a good CRC,
    or -1 if there is none."""
    marker = bytes([OP_CHUNK])
    size = len(data)
    while True:
        pos = data.find(marker, pos)
        if pos < 0 or size - pos < RECORD_PREFIX + _SMALLEST_CHUNK_BODY:
            return -1
        end = pos + RECORD_PREFIX + U64.unpack_from(data, pos + 1)[0]
        if end <= size and end - pos - RECORD_PREFIX >= _SMALLEST_CHUNK_BODY:
            try:
                chunk_records(read_chunk(Cursor(data, pos + RECORD_PREFIX, end), pos))
            except CorruptLog:
                pass
            else:
                return pos
        pos += 1


class Salvage:
    """The damage policy of one read: raise (``enabled=False``) or note and go on."""

    def __init__(self, data: bytes, enabled: bool) -> None:
        self.data = data
        self.enabled = enabled
        self.problems: list[str] = []

    def problem(self, text: str) -> None:
        """A problem of the file as a whole (counts that disagree, a missing record)."""
        if not self.enabled:
            raise CorruptLog(0, text)
        self.problems.append(text)

    def framing(self, pos: int, problem: str, offset: int | None = None) -> int:
        """Damage to the framing at ``pos``: the offset of the next readable chunk (-1: none)."""
        where = pos if offset is None else offset
        if not self.enabled:
            raise CorruptLog(where, problem)
        self.problems.append(f"{problem} (at byte {where})")
        return next_chunk(self.data, pos + 1)

    def record(self, err: CorruptLog) -> None:
        """A record whose framing is sound but whose contents are damaged (it is skipped)."""
        if not self.enabled:
            raise err
        self.problems.append(str(err))

    def unreadable_chunk(self, chunk: ChunkRecord, err: CorruptLog) -> ChunkInfo:
        """A chunk that does not decompress or fails its CRC."""
        self.record(err)
        return ChunkInfo(
            chunk.offset,
            chunk.record_bytes,
            chunk.start_ns,
            chunk.end_ns,
            0,
            0,
            ok=False,
            problem=err.problem,
        )

    def damaged_chunk(self, chunk: ChunkRecord, err: CorruptLog) -> ChunkInfo:
        """A chunk that decompresses but whose records are not sound."""
        if not self.enabled:
            raise CorruptLog(
                chunk.offset, f"a chunk whose records are damaged: {err.problem}"
            ) from err
        self.problems.append(f"a chunk whose records are damaged (at byte {chunk.offset})")
        return ChunkInfo(
            chunk.offset,
            chunk.record_bytes,
            chunk.start_ns,
            chunk.end_ns,
            0,
            chunk.uncompressed_size,
            ok=False,
            problem=err.problem,
        )

"""MCAP framing: the file's magic, its records' opcodes and fields, read with bounds checks.

Every reader here takes the whole file (or one chunk's records) as ``bytes`` and an offset, and
raises ``CorruptLog`` naming the byte where the data stops being what the MCAP format holds.
``RecordDamaged`` marks damage inside a record whose length field is sound, so a salvaging
reader can step over just that record.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

import numpy as np

from benchrig.errors import CorruptLog

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 7, 8, 9, 10
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 11, 12, 13, 14, 15
KNOWN_OPCODES = frozenset(range(1, 16))
RECORD_PREFIX = 1 + 8  # opcode, length
FOOTER_RECORD = RECORD_PREFIX + 20
DATA_END_RECORD = RECORD_PREFIX + 4
MESSAGE_HEADER = RECORD_PREFIX + 2 + 4 + 8 + 8  # channel, sequence, log and publish time
CHUNK_HEAD = struct.Struct("<QQQI")  # start and end time, uncompressed size, CRC

U16 = struct.Struct("<H")
U32 = struct.Struct("<I")
U64 = struct.Struct("<Q")
_SUMMARY_POINTERS = struct.Struct("<QQI")  # footer: summary start, summary offset start, CRC


class RecordDamaged(CorruptLog):
    """Damage inside a record whose framing is sound: salvage skips just that record."""


@dataclass(frozen=True)
class SchemaRecord:
    """An MCAP Schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelRecord:
    """An MCAP Channel record."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class AttachmentRecord:
    """An MCAP Attachment, its data byte-for-byte."""

    name: str
    media_type: str
    data: bytes
    log_time_ns: int
    create_time_ns: int


@dataclass(frozen=True)
class Statistics:
    """An MCAP Statistics record (summary section)."""

    message_count: int
    chunk_count: int
    message_start_ns: int
    message_end_ns: int
    channel_message_counts: dict[int, int]


@dataclass(frozen=True)
class ChunkRecord:
    """A Chunk record as stored: its header fields and its compressed records."""

    offset: int
    record_bytes: int
    start_ns: int
    end_ns: int
    uncompressed_size: int
    crc: int
    compression: str
    compressed: bytes | memoryview


class Cursor:
    """Bounds-checked little-endian reads from one record body, ``data[start:end]``."""

    __slots__ = ("base", "data", "end", "pos")

    def __init__(self, data: bytes, start: int, end: int) -> None:
        self.data = data
        self.pos = start
        self.end = end
        self.base = start

    def need(self, size: int) -> int:
        """Claim ``size`` bytes; returns where they start."""
        pos = self.pos
        if size < 0 or pos + size > self.end:
            raise CorruptLog(pos, f"a field of {size} bytes runs past the end of its record")
        self.pos = pos + size
        return pos

    def u16(self) -> int:
        return int(U16.unpack_from(self.data, self.need(2))[0])

    def u32(self) -> int:
        return int(U32.unpack_from(self.data, self.need(4))[0])

    def u64(self) -> int:
        return int(U64.unpack_from(self.data, self.need(8))[0])

    def raw(self, size: int) -> bytes:
        pos = self.need(size)
        return self.data[pos : pos + size]

    def string(self) -> str:
        size = self.u32()
        pos = self.pos
        raw = self.raw(size)
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as err:
            raise CorruptLog(pos, "a string that is not UTF-8") from err

    def string_map(self) -> dict[str, str]:
        size = self.u32()
        stop = self.pos + size
        if stop > self.end:
            raise CorruptLog(self.pos, "a map runs past the end of its record")
        result: dict[str, str] = {}
        while self.pos < stop:
            key = self.string()
            result[key] = self.string()
        if self.pos != stop:
            raise CorruptLog(self.pos, "a map whose entries overrun its length")
        return result


def record_at(data: bytes, pos: int) -> tuple[int, int]:
    """``(opcode, end)`` of the record starting at ``pos`` (``end`` may lie past the data)."""
    return data[pos], pos + RECORD_PREFIX + U64.unpack_from(data, pos + 1)[0]


def read_schema(cursor: Cursor) -> SchemaRecord:
    schema_id = cursor.u16()
    return SchemaRecord(schema_id, cursor.string(), cursor.string(), cursor.raw(cursor.u32()))


def read_channel(cursor: Cursor) -> ChannelRecord:
    channel_id = cursor.u16()
    schema_id = cursor.u16()
    return ChannelRecord(
        channel_id, schema_id, cursor.string(), cursor.string(), cursor.string_map()
    )


def read_attachment(cursor: Cursor) -> AttachmentRecord:
    """An Attachment record; ``RecordDamaged`` if it fails its CRC."""
    body = cursor.pos
    log_time = cursor.u64()
    create_time = cursor.u64()
    name = cursor.string()
    media_type = cursor.string()
    data = cursor.raw(cursor.u64())
    crc_at = cursor.pos
    crc = cursor.u32()
    if crc and zlib.crc32(memoryview(cursor.data)[body:crc_at]) != crc:
        raise RecordDamaged(body, f"attachment {name!r} fails its CRC")
    return AttachmentRecord(name, media_type, data, log_time, create_time)


def read_statistics(cursor: Cursor) -> Statistics:
    message_count = cursor.u64()
    cursor.u16()  # schemas
    cursor.u32()  # channels
    cursor.u32()  # attachments
    cursor.u32()  # metadata
    chunk_count = cursor.u32()
    start = cursor.u64()
    end = cursor.u64()
    size = cursor.u32()
    at = cursor.need(size)
    if size % 10:
        raise CorruptLog(at, "channel message counts whose length is not a multiple of 10")
    pairs = np.frombuffer(
        cursor.data, dtype=[("ch", "<u2"), ("n", "<u8")], count=size // 10, offset=at
    )
    counts = {int(ch): int(n) for ch, n in zip(pairs["ch"], pairs["n"], strict=True)}
    return Statistics(message_count, chunk_count, start, end, counts)


def read_message_index(cursor: Cursor) -> tuple[int, np.ndarray]:
    """A MessageIndex record: its channel and its ``(log time, offset)`` pairs."""
    channel = cursor.u16()
    size = cursor.u32()
    at = cursor.need(size)
    if size % 16:
        raise CorruptLog(at, "a message index whose length is not a multiple of 16")
    entries = np.frombuffer(cursor.data, dtype="<u8", count=size // 8, offset=at)
    return channel, entries.reshape(-1, 2)


def read_chunk(cursor: Cursor, offset: int) -> ChunkRecord:
    start_ns = cursor.u64()
    end_ns = cursor.u64()
    uncompressed_size = cursor.u64()
    crc = cursor.u32()
    compression = cursor.string()
    size = cursor.u64()
    at = cursor.need(size)
    compressed = memoryview(cursor.data)[at : at + size]  # no copy: a long file is held once
    return ChunkRecord(
        offset,
        cursor.end - offset,
        start_ns,
        end_ns,
        uncompressed_size,
        crc,
        compression,
        compressed,
    )


def chunk_span(data: bytes, pos: int) -> tuple[int, int, int] | None:
    """``(start_ns, end_ns, uncompressed size)`` from a chunk's head, or None if it is cut."""
    if len(data) - pos < RECORD_PREFIX + CHUNK_HEAD.size:
        return None
    start, end, uncompressed, _ = CHUNK_HEAD.unpack_from(data, pos + RECORD_PREFIX)
    return int(start), int(end), int(uncompressed)


def check_magic(data: bytes) -> None:
    """The file starts with the MCAP magic, or ``CorruptLog`` says how it does not."""
    if not data:
        raise CorruptLog(0, "an empty file (0 bytes)")
    if len(data) < len(MAGIC) or data[: len(MAGIC)] != MAGIC:
        if MAGIC.startswith(data[: len(MAGIC)]):
            raise CorruptLog(0, f"a file of {len(data)} bytes, cut inside the MCAP magic")
        raise CorruptLog(0, "not an MCAP file (bad magic)")


def claims_finished(data: bytes) -> bool:
    """Long enough for a footer and ends in the magic: the writer says it finished the file."""
    return len(data) >= 2 * len(MAGIC) + FOOTER_RECORD and data.endswith(MAGIC)


def check_finished(data: bytes) -> tuple[bool, bool]:
    """Check the footer, the summary CRC and the data-section CRC of a finished file.

    Returns whether the summary CRC and the data CRC were present (and so checked).
    """
    footer_at = len(data) - len(MAGIC) - FOOTER_RECORD
    if data[footer_at] != OP_FOOTER or U64.unpack_from(data, footer_at + 1)[0] != 20:
        raise CorruptLog(footer_at, "the file ends in the MCAP magic but has no valid footer")
    summary_start, _, summary_crc = _SUMMARY_POINTERS.unpack_from(data, footer_at + 9)
    if summary_start and not len(MAGIC) < summary_start <= footer_at:
        raise CorruptLog(footer_at, f"the footer points outside the file ({summary_start})")
    crc_from = summary_start or footer_at
    if summary_crc and zlib.crc32(memoryview(data)[crc_from : footer_at + 25]) != summary_crc:
        raise CorruptLog(crc_from, "the summary section fails its CRC")
    data_end_at = crc_from - DATA_END_RECORD
    if (
        data_end_at < len(MAGIC)
        or data[data_end_at] != OP_DATA_END
        or U64.unpack_from(data, data_end_at + 1)[0] != 4
    ):
        raise CorruptLog(max(data_end_at, 0), "no DataEnd record before the summary")
    data_crc = U32.unpack_from(data, data_end_at + 9)[0]
    if data_crc and zlib.crc32(memoryview(data)[:data_end_at]) != data_crc:
        raise CorruptLog(0, "the data section fails its CRC: the file was altered")
    return bool(summary_crc), bool(data_crc)

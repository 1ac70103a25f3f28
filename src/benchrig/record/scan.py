"""A checking, vectorised scan of an MCAP file, finished or cut short.

The stock reader cannot open a file without its footer and decodes one message at a time. This
scan walks the top-level records once, checks every CRC the file carries (data section, summary,
chunks, attachments), decompresses each chunk and locates its messages with numpy from the
chunk's message indexes (checked against the chunk bytes, with a plain scan as the fallback).
A cut file yields every complete chunk; damage raises ``CorruptLog`` unless ``salvage`` is set,
in which case the damaged chunks are skipped and reported.
"""

from __future__ import annotations

import struct
import threading
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

try:  # the mcap package requires both codecs; import them the same guarded way it does
    import zstandard
except ImportError:  # pragma: no cover
    zstandard = None  # type: ignore[assignment]
try:
    import lz4.frame as lz4_frame
except ImportError:  # pragma: no cover
    lz4_frame = None

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 7, 8, 9, 10
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 11, 12, 13, 14, 15
_KNOWN_OPCODES = frozenset(range(1, 16))
_FOOTER_RECORD = 1 + 8 + 20
_DATA_END_RECORD = 1 + 8 + 4
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log and publish time
_MAX_CHUNK_BYTES = 1 << 30
_MAX_RATIO = 4096  # no honest chunk decompresses to more than this times its compressed size

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")
_MESSAGE_FIELDS = struct.Struct("<HIQQ")


class CorruptLog(Exception):
    """The bytes at ``offset`` are not what an MCAP file holds there."""

    def __init__(self, offset: int, problem: str) -> None:
        super().__init__(f"{problem} (at byte {offset})")
        self.offset = offset
        self.problem = problem


class _Intact(CorruptLog):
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


@dataclass
class MessageBlock:
    """Messages of one channel from one chunk: payload ``buf[start:end]``, times in ns."""

    buf: bytes
    start: np.ndarray
    end: np.ndarray
    log_time: np.ndarray
    publish_time: np.ndarray
    sequence: np.ndarray

    def messages(self) -> Iterator[tuple[int, int, int, bytes]]:
        """``(log_time_ns, publish_time_ns, sequence, payload)`` of each message, in order."""
        for start, end, log_time, publish, seq in zip(
            self.start.tolist(),
            self.end.tolist(),
            self.log_time.tolist(),
            self.publish_time.tolist(),
            self.sequence.tolist(),
            strict=True,
        ):
            yield log_time, publish, seq, self.buf[start:end]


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


@dataclass(frozen=True)
class Statistics:
    """An MCAP Statistics record (summary section)."""

    message_count: int
    chunk_count: int
    message_start_ns: int
    message_end_ns: int
    channel_message_counts: dict[int, int]


@dataclass
class Scan:
    """Everything one pass over the file found."""

    file_bytes: int
    profile: str = ""
    library: str = ""
    schemas: dict[int, SchemaRecord] = field(default_factory=dict)
    channels: dict[int, ChannelRecord] = field(default_factory=dict)
    blocks: dict[int, list[MessageBlock]] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    attachments: list[AttachmentRecord] = field(default_factory=list)
    chunks: list[ChunkInfo] = field(default_factory=list)
    statistics: Statistics | None = None
    finished: bool = False  # a footer and closing magic were found
    data_crc_checked: bool = False
    summary_crc_checked: bool = False
    readable_bytes: int = 0  # end of the last complete record
    cut_record_opcode: int | None = None  # the record the file ends inside, if any
    cut_chunk_start_ns: int | None = None
    cut_chunk_end_ns: int | None = None
    cut_chunk_uncompressed_bytes: int | None = None
    problems: list[str] = field(default_factory=list)  # damage skipped in salvage mode
    orphan_messages: int = 0  # messages whose channel record is missing (salvage mode)

    @property
    def truncated(self) -> bool:
        """The file stops before its footer: it was cut (killed process, full disk)."""
        return not self.finished

    @property
    def unreadable_bytes(self) -> int:
        """Bytes after the last complete record."""
        return self.file_bytes - self.readable_bytes

    @property
    def message_count(self) -> int:
        """Messages read, every channel."""
        return sum(len(block.start) for blocks in self.blocks.values() for block in blocks)


class _Cursor:
    """Bounds-checked little-endian reads from one record body."""

    __slots__ = ("base", "data", "end", "pos")

    def __init__(self, data: bytes, start: int, end: int) -> None:
        self.data = data
        self.pos = start
        self.end = end
        self.base = start

    def need(self, size: int) -> int:
        pos = self.pos
        if size < 0 or pos + size > self.end:
            raise CorruptLog(pos, f"a field of {size} bytes runs past the end of its record")
        self.pos = pos + size
        return pos

    def u16(self) -> int:
        return int(_U16.unpack_from(self.data, self.need(2))[0])

    def u32(self) -> int:
        return int(_U32.unpack_from(self.data, self.need(4))[0])

    def u64(self) -> int:
        return int(_U64.unpack_from(self.data, self.need(8))[0])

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

    def done(self, what: str) -> None:
        # MCAP allows fields appended by later versions: extra bytes are fine, fewer are not.
        if self.pos > self.end:  # pragma: no cover - need() prevents it
            raise CorruptLog(self.pos, f"{what} record overruns its length")


def _decompress(compression: str, data: bytes, size: int, offset: int) -> bytes:
    if size > _MAX_CHUNK_BYTES or size > _MAX_RATIO * max(len(data), 1) + 4096:
        raise CorruptLog(offset, f"a chunk claiming an implausible {size} bytes uncompressed")
    try:
        if compression == "":
            out = data
        elif compression == "zstd":
            if zstandard is None:  # pragma: no cover
                raise CorruptLog(offset, "zstd chunk but the zstandard package is missing")
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4":
            if lz4_frame is None:  # pragma: no cover
                raise CorruptLog(offset, "lz4 chunk but the lz4 package is missing")
            out = lz4_frame.decompress(data)
        else:
            raise CorruptLog(offset, f"a chunk with unknown compression {compression[:20]!r}")
    except CorruptLog:
        raise
    except Exception as err:  # the codecs raise their own error types on bad input
        raise CorruptLog(offset, f"a {compression} chunk that does not decompress ({err})") from err
    if len(out) != size:
        raise CorruptLog(offset, f"a chunk of {len(out)} bytes where its header says {size}")
    return bytes(out)


class _Scanner:
    def __init__(self, data: bytes, salvage: bool) -> None:
        self.data = data
        self.salvage = salvage
        self.scan = Scan(file_bytes=len(data))
        self.pending: tuple[int, int, bytes, int, int] | None = None  # chunk waiting for indexes
        self.pending_indexes: list[tuple[int, np.ndarray]] = []

    # ---------------------------------------------------------------- entry

    def run(self) -> Scan:
        data = self.data
        if not data:
            raise CorruptLog(0, "an empty file (0 bytes)")
        if len(data) < len(MAGIC) or data[: len(MAGIC)] != MAGIC:
            if MAGIC.startswith(data[: len(MAGIC)]):
                raise CorruptLog(0, f"a file of {len(data)} bytes, cut inside the MCAP magic")
            raise CorruptLog(0, "not an MCAP file (bad magic)")
        claims_finished = len(data) >= 2 * len(MAGIC) + _FOOTER_RECORD and data.endswith(MAGIC)
        if claims_finished and not self.salvage:
            self._check_finished_file()
        self._walk(strict_end=claims_finished and not self.salvage, finished=claims_finished)
        self._check_consistency()
        return self.scan

    # ---------------------------------------------------------------- finished files

    def _check_finished_file(self) -> None:
        """Check the footer, the summary CRC and the data-section CRC before anything else."""
        data = self.data
        footer_at = len(data) - len(MAGIC) - _FOOTER_RECORD
        if data[footer_at] != OP_FOOTER or _U64.unpack_from(data, footer_at + 1)[0] != 20:
            raise CorruptLog(footer_at, "the file ends in the MCAP magic but has no valid footer")
        summary_start, _, summary_crc = struct.unpack_from("<QQI", data, footer_at + 9)
        if summary_start and not len(MAGIC) < summary_start <= footer_at:
            raise CorruptLog(footer_at, f"the footer points outside the file ({summary_start})")
        crc_from = summary_start or footer_at
        if summary_crc:
            if zlib.crc32(memoryview(data)[crc_from : footer_at + 25]) != summary_crc:
                raise CorruptLog(crc_from, "the summary section fails its CRC")
            self.scan.summary_crc_checked = True
        data_end_at = crc_from - _DATA_END_RECORD
        if (
            data_end_at < len(MAGIC)
            or data[data_end_at] != OP_DATA_END
            or _U64.unpack_from(data, data_end_at + 1)[0] != 4
        ):
            raise CorruptLog(max(data_end_at, 0), "no DataEnd record before the summary")
        data_crc = _U32.unpack_from(data, data_end_at + 9)[0]
        if data_crc:
            if zlib.crc32(memoryview(data)[:data_end_at]) != data_crc:
                raise CorruptLog(0, "the data section fails its CRC: the file was altered")
            self.scan.data_crc_checked = True

    # ---------------------------------------------------------------- the walk

    def _walk(self, *, strict_end: bool, finished: bool) -> None:
        data = self.data
        size = len(data)
        pos = len(MAGIC)
        first = True
        while True:
            if pos == size:
                break
            if size - pos < 9:
                if strict_end:
                    raise CorruptLog(pos, "a record header cut by the end of the file")
                self._cut(pos, data[pos] if size > pos else None)
                break
            opcode = data[pos]
            length = _U64.unpack_from(data, pos + 1)[0]
            end = pos + 9 + length
            if opcode not in _KNOWN_OPCODES:
                pos = self._damaged(pos, f"an unknown record opcode 0x{opcode:02x}")
                if pos < 0:
                    break
                first = False
                continue
            if end > size:
                if strict_end:
                    raise CorruptLog(pos, "a record runs past the end of the file")
                if finished and not first:  # salvaging a file that was finished: damage, no cut
                    pos = self._damaged(pos, "a record runs past the end of the file")
                    if pos < 0:
                        break
                    continue
                self._cut(pos, opcode)
                break
            if first and opcode != OP_HEADER:
                raise CorruptLog(pos, "the first record is not an MCAP Header")
            if not first and opcode == OP_HEADER:
                pos = self._damaged(pos, "a second Header record")
                if pos < 0:
                    break
                continue
            first = False
            if opcode != OP_MESSAGE_INDEX:
                self._finish_chunk()
            try:
                self._record(opcode, pos, pos + 9, end)
            except _Intact as err:
                if first or not self.salvage:
                    raise
                self._skip(opcode, pos, end, err)
                self.scan.readable_bytes = end
                pos = end
                continue
            except CorruptLog as err:
                if first:
                    raise
                pos = self._damaged(pos, err.problem, err.offset)
                if pos < 0:
                    break
                continue
            self.scan.readable_bytes = end
            if opcode == OP_FOOTER:
                if data[end:] != MAGIC:
                    raise CorruptLog(end, "the footer is not followed by the closing MCAP magic")
                self.scan.finished = True
                self.scan.readable_bytes = size
                break
            pos = end
        self._finish_chunk()
        if first:
            raise CorruptLog(len(MAGIC), "the file ends before its MCAP Header is complete")

    def _cut(self, pos: int, opcode: int | None) -> None:
        """The file ends inside the record at ``pos``: note what the cut record would hold."""
        self.scan.cut_record_opcode = opcode
        if opcode == OP_CHUNK and len(self.data) - pos >= 9 + _CHUNK_HEAD.size:
            start, end, uncompressed, _ = _CHUNK_HEAD.unpack_from(self.data, pos + 9)
            if start <= end:
                self.scan.cut_chunk_start_ns = int(start)
                self.scan.cut_chunk_end_ns = int(end)
                self.scan.cut_chunk_uncompressed_bytes = int(uncompressed)

    def _skip(self, opcode: int, pos: int, end: int, err: CorruptLog) -> None:
        """Salvage: note a damaged record whose framing is sound, and step over it."""
        self.scan.problems.append(str(err))
        self.pending = None
        self.pending_indexes = []
        if opcode == OP_CHUNK:
            start = stop = 0
            if end - pos >= 9 + _CHUNK_HEAD.size:
                start, stop, _, _ = _CHUNK_HEAD.unpack_from(self.data, pos + 9)
            self.scan.chunks.append(
                ChunkInfo(pos, end - pos, start, stop, 0, 0, ok=False, problem=err.problem)
            )

    def _damaged(self, pos: int, problem: str, offset: int | None = None) -> int:
        """Raise, or (salvage) note the damage and return the next chunk's offset (-1: none)."""
        where = pos if offset is None else offset
        if not self.salvage:
            raise CorruptLog(where, problem)
        self.scan.problems.append(f"{problem} (at byte {where})")
        self.pending = None
        self.pending_indexes = []
        return self._resync(pos + 1)

    def _resync(self, pos: int) -> int:
        """The offset of the next record that parses as a chunk with a good CRC, or -1."""
        data = self.data
        size = len(data)
        while True:
            pos = data.find(b"\x06", pos)
            if pos < 0 or size - pos < 9 + _CHUNK_HEAD.size + 4:
                return -1
            length = _U64.unpack_from(data, pos + 1)[0]
            if pos + 9 + length <= size and length >= _CHUNK_HEAD.size + 12:
                try:
                    self._read_chunk(pos + 9, pos + 9 + length, pos)
                except CorruptLog:
                    pass
                else:
                    return pos
            pos += 1

    # ---------------------------------------------------------------- records

    def _record(self, opcode: int, pos: int, body: int, end: int) -> None:
        cursor = _Cursor(self.data, body, end)
        scan = self.scan
        if opcode == OP_HEADER:
            scan.profile = cursor.string()
            scan.library = cursor.string()
        elif opcode == OP_SCHEMA:
            self._schema(cursor)
        elif opcode == OP_CHANNEL:
            self._channel(cursor)
        elif opcode == OP_MESSAGE:
            self._top_level_message(pos, end)
        elif opcode == OP_CHUNK:
            self.pending = (pos, end - pos, *self._read_chunk(body, end, pos))
            self.pending_indexes = []
        elif opcode == OP_MESSAGE_INDEX:
            channel = cursor.u16()
            size = cursor.u32()
            at = cursor.need(size)
            if size % 16:
                raise CorruptLog(at, "a message index whose length is not a multiple of 16")
            if self.pending is not None:
                entries = np.frombuffer(self.data, dtype="<u8", count=size // 8, offset=at)
                self.pending_indexes.append((channel, entries.reshape(-1, 2)))
        elif opcode == OP_ATTACHMENT:
            self._attachment(cursor, body, end)
        elif opcode == OP_METADATA:
            name = cursor.string()
            scan.metadata.append((name, cursor.string_map()))
        elif opcode == OP_STATISTICS:
            self._statistics(cursor)
        elif opcode == OP_DATA_END:
            crc = cursor.u32()
            if crc and not scan.data_crc_checked:
                if zlib.crc32(memoryview(self.data)[:pos]) != crc:
                    raise _Intact(0, "the data section fails its CRC: the file was altered")
                scan.data_crc_checked = True
        elif opcode == OP_FOOTER:
            cursor.need(20)
        # Chunk, attachment and metadata indexes and summary offsets: the walk needs none of them.
        cursor.done("a")

    def _schema(self, cursor: _Cursor) -> None:
        schema_id = cursor.u16()
        record = SchemaRecord(schema_id, cursor.string(), cursor.string(), cursor.raw(cursor.u32()))
        known = self.scan.schemas.get(schema_id)
        if known is not None and known != record:
            raise CorruptLog(cursor.base, f"two different schemas with id {schema_id}")
        self.scan.schemas[schema_id] = record

    def _channel(self, cursor: _Cursor) -> None:
        channel_id = cursor.u16()
        schema_id = cursor.u16()
        record = ChannelRecord(
            channel_id, schema_id, cursor.string(), cursor.string(), cursor.string_map()
        )
        known = self.scan.channels.get(channel_id)
        if known is not None and known != record:
            raise CorruptLog(cursor.base, f"two different channels with id {channel_id}")
        self.scan.channels[channel_id] = record

    def _attachment(self, cursor: _Cursor, body: int, end: int) -> None:
        log_time = cursor.u64()
        create_time = cursor.u64()
        name = cursor.string()
        media_type = cursor.string()
        data = cursor.raw(cursor.u64())
        crc_at = cursor.pos
        crc = cursor.u32()
        if crc and zlib.crc32(memoryview(self.data)[body:crc_at]) != crc:
            raise _Intact(body, f"attachment {name!r} fails its CRC")
        self.scan.attachments.append(
            AttachmentRecord(name, media_type, data, log_time, create_time)
        )

    def _statistics(self, cursor: _Cursor) -> None:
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
            self.data, dtype=[("ch", "<u2"), ("n", "<u8")], count=size // 10, offset=at
        )
        counts = {int(ch): int(n) for ch, n in zip(pairs["ch"], pairs["n"], strict=True)}
        self.scan.statistics = Statistics(message_count, chunk_count, start, end, counts)

    def _read_chunk(self, body: int, end: int, pos: int) -> tuple[bytes, int, int]:
        """Decompress and CRC-check a chunk; returns its records and its time span."""
        cursor = _Cursor(self.data, body, end)
        start_ns = cursor.u64()
        end_ns = cursor.u64()
        uncompressed_size = cursor.u64()
        crc = cursor.u32()
        compression = cursor.string()
        compressed = cursor.raw(cursor.u64())
        try:
            records = _decompress(compression, compressed, uncompressed_size, pos)
        except CorruptLog as err:
            raise _Intact(pos, err.problem) from err
        if crc and zlib.crc32(records) != crc:
            raise _Intact(pos, "a chunk fails its CRC")
        return records, start_ns, end_ns

    # ---------------------------------------------------------------- chunk contents

    def _finish_chunk(self) -> None:
        """Locate the pending chunk's messages, from its indexes where they are sound."""
        if self.pending is None:
            return
        pos, record_bytes, records, start_ns, end_ns = self.pending
        indexes = self.pending_indexes
        self.pending = None
        self.pending_indexes = []
        try:
            located = self._indexed_offsets(records, indexes)
            if located is None:
                offsets = self._scan_chunk(records, pos)
                located = (offsets, _headers(records, offsets))
            count = self._add_messages(records, *located, pos, start_ns, end_ns)
        except CorruptLog as err:
            if not self.salvage:
                raise CorruptLog(pos, f"a chunk whose records are damaged: {err.problem}") from err
            self.scan.problems.append(f"a chunk whose records are damaged (at byte {pos})")
            self.scan.chunks.append(
                ChunkInfo(
                    pos,
                    record_bytes,
                    start_ns,
                    end_ns,
                    0,
                    len(records),
                    ok=False,
                    problem=err.problem,
                )
            )
            return
        self.scan.chunks.append(
            ChunkInfo(pos, record_bytes, start_ns, end_ns, count, len(records), ok=True)
        )

    def _indexed_offsets(
        self, records: bytes, indexes: list[tuple[int, np.ndarray]]
    ) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
        """Message offsets and headers from the indexes if they account for every message."""
        if not indexes:
            return None
        entries = np.concatenate([entry for _, entry in indexes])
        offsets = np.sort(entries[:, 1].astype(np.int64))
        size = len(records)
        if len(offsets) == 0 or offsets[-1] > size - _MESSAGE_HEADER or offsets[0] < 0:
            return None
        if np.any(np.diff(offsets) <= 0):
            return None
        header = _headers(records, offsets)
        ends = offsets + 9 + header["len"].astype(np.int64)
        if (
            np.any(header["op"] != OP_MESSAGE)
            or np.any(header["len"] < _MESSAGE_HEADER - 9)
            or np.any(header["len"] > size)
            or ends[-1] > size
            or np.any(ends[:-1] > offsets[1:])
        ):
            return None
        # The gaps between indexed messages must hold only schema and channel records.
        gap_starts = np.concatenate(([0], ends))
        gap_ends = np.concatenate((offsets, [size]))
        for gap_start, gap_end in zip(
            gap_starts[gap_starts < gap_ends].tolist(),
            gap_ends[gap_starts < gap_ends].tolist(),
            strict=True,
        ):
            if not self._definitions_only(records, gap_start, gap_end):
                return None
        return offsets, header

    def _definitions_only(self, records: bytes, start: int, end: int) -> bool:
        """Parse the schema and channel records in ``records[start:end]``; False if any message."""
        pos = start
        while pos < end:
            if end - pos < 9:
                raise CorruptLog(pos, "a record header cut inside a chunk")
            opcode = records[pos]
            length = _U64.unpack_from(records, pos + 1)[0]
            stop = pos + 9 + length
            if stop > end:
                return False
            if opcode == OP_MESSAGE:
                return False
            self._chunk_definition(records, opcode, pos, stop)
            pos = stop
        return True

    def _chunk_definition(self, records: bytes, opcode: int, pos: int, stop: int) -> None:
        cursor = _Cursor(records, pos + 9, stop)
        if opcode == OP_SCHEMA:
            self._schema(cursor)
        elif opcode == OP_CHANNEL:
            self._channel(cursor)
        elif opcode not in _KNOWN_OPCODES:
            raise CorruptLog(pos, f"an unknown record opcode 0x{opcode:02x} inside a chunk")
        else:
            raise CorruptLog(pos, f"a record with opcode 0x{opcode:02x} inside a chunk")

    def _scan_chunk(self, records: bytes, chunk_pos: int) -> np.ndarray:
        """The plain scan: walk the chunk's records one by one (no usable message index)."""
        offsets: list[int] = []
        pos = 0
        end = len(records)
        unpack = _U64.unpack_from
        while pos < end:
            if end - pos < 9:
                raise CorruptLog(chunk_pos, "a record header cut inside a chunk")
            opcode = records[pos]
            stop = pos + 9 + unpack(records, pos + 1)[0]
            if stop > end:
                raise CorruptLog(chunk_pos, "a record runs past the end of its chunk")
            if opcode == OP_MESSAGE:
                if stop - pos < _MESSAGE_HEADER:
                    raise CorruptLog(chunk_pos, "a message record too short for its header")
                offsets.append(pos)
            else:
                self._chunk_definition(records, opcode, pos, stop)
            pos = stop
        return np.asarray(offsets, dtype=np.int64)

    def _add_messages(
        self,
        records: bytes,
        offsets: np.ndarray,
        header: dict[str, np.ndarray],
        pos: int,
        start_ns: int,
        end_ns: int,
    ) -> int:
        if len(offsets) == 0:
            return 0
        log_time = header["log"]
        spanned = start_ns or end_ns  # a writer may leave the span at zero
        if spanned and (int(log_time.min()) < start_ns or int(log_time.max()) > end_ns):
            raise CorruptLog(pos, "messages outside the time span in their chunk's header")
        self._split_by_channel(records, offsets, header)
        return len(offsets)

    def _top_level_message(self, pos: int, end: int) -> None:
        if end - pos < _MESSAGE_HEADER:
            raise CorruptLog(pos, "a message record too short for its header")
        record = self.data[pos:end]
        offsets = np.zeros(1, dtype=np.int64)
        self._split_by_channel(record, offsets, _headers(record, offsets))

    def _split_by_channel(
        self, buf: bytes, offsets: np.ndarray, header: dict[str, np.ndarray]
    ) -> None:
        channels = header["ch"]
        starts = offsets + _MESSAGE_HEADER
        ends = offsets + 9 + header["len"].astype(np.int64)
        single = bool(np.all(channels == channels[0]))
        unique = [int(channels[0])] if single else np.unique(channels).tolist()
        for channel in unique:
            pick: Any = slice(None) if single else channels == channel
            block = MessageBlock(
                buf,
                starts[pick],
                ends[pick],
                header["log"][pick],
                header["pub"][pick],
                header["seq"][pick],
            )
            self.scan.blocks.setdefault(int(channel), []).append(block)

    # ---------------------------------------------------------------- whole-file checks

    def _check_consistency(self) -> None:
        scan = self.scan
        for channel_id in list(scan.blocks):
            channel = scan.channels.get(channel_id)
            if channel is None:
                count = sum(len(block.start) for block in scan.blocks[channel_id])
                problem = f"{count} messages on channel {channel_id}, which has no Channel record"
                if not self.salvage:
                    raise CorruptLog(0, problem)
                scan.problems.append(problem)
                scan.orphan_messages += count
                del scan.blocks[channel_id]
            elif channel.schema_id and channel.schema_id not in scan.schemas:
                problem = (
                    f"channel {channel.topic!r} names schema {channel.schema_id}, not in the file"
                )
                if not self.salvage:
                    raise CorruptLog(0, problem)
                scan.problems.append(problem)
        stats = scan.statistics
        if stats is not None and scan.finished and not scan.problems:
            counts = {
                channel_id: sum(len(block.start) for block in blocks)
                for channel_id, blocks in scan.blocks.items()
            }
            expected = {ch: n for ch, n in stats.channel_message_counts.items() if n}
            if stats.message_count != scan.message_count or (expected and expected != counts):
                problem = (
                    f"the summary counts {stats.message_count} messages, the chunks hold "
                    f"{scan.message_count}"
                )
                if not self.salvage:
                    raise CorruptLog(0, problem)
                scan.problems.append(problem)


_U64_3 = np.uint64(3)
_U64_7 = np.uint64(7)
_U64_1 = np.uint64(1)
_U64_63 = np.uint64(63)


def _u64_at(words: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Little-endian uint64 at arbitrary byte positions, from two aligned words each."""
    word = positions >> _U64_3
    shift = (positions & _U64_7) << _U64_3
    # The high part is shifted in two steps so that a shift of 0 gives 0, not the whole word.
    value: np.ndarray = (words[word] >> shift) | (
        (words[word + _U64_1] << (_U64_63 - shift)) << _U64_1
    )
    return value


class _Words:
    """A reusable, zero-padded uint64 copy of a buffer (no fresh pages for every chunk)."""

    def __init__(self) -> None:
        self._array = np.zeros(0, dtype="<u8")

    def of(self, buf: bytes) -> np.ndarray:
        whole = len(buf) // 8
        need = whole + 3
        if len(self._array) < need:
            self._array = np.zeros(max(need, 2 * len(self._array)), dtype="<u8")
        array = self._array
        array[:whole] = np.frombuffer(buf, dtype="<u8", count=whole)
        tail = buf[whole * 8 :] + bytes(16)
        array[whole : whole + 2] = np.frombuffer(tail, dtype="<u8", count=2)
        return array[:need]


_WORDS = threading.local()


def _headers(buf: bytes, offsets: np.ndarray) -> dict[str, np.ndarray]:
    """The fixed fields of the message records at ``offsets`` (opcode, length, channel, ...)."""
    words_of = getattr(_WORDS, "value", None)
    if words_of is None:
        words_of = _WORDS.value = _Words()
    words = words_of.of(buf)
    at = offsets.astype(np.uint64)
    channel_and_sequence = _u64_at(words, at + np.uint64(9))
    return {
        "op": np.frombuffer(buf, dtype=np.uint8)[offsets],
        "len": _u64_at(words, at + _U64_1),
        "ch": (channel_and_sequence & np.uint64(0xFFFF)).astype(np.uint16),
        "seq": ((channel_and_sequence >> np.uint64(16)) & np.uint64(0xFFFFFFFF)).astype(np.uint32),
        "log": _u64_at(words, at + np.uint64(15)),
        "pub": _u64_at(words, at + np.uint64(23)),
    }


def scan_bytes(data: bytes, *, salvage: bool = False) -> Scan:
    """Scan a whole MCAP file held in memory; raises ``CorruptLog`` on damage unless salvaging."""
    return _Scanner(data, salvage).run()

"""Chunk location: decompress a chunk, check it, and find every message in it with numpy.

A chunk's message indexes say where its messages are; they are used when they account for every
message (checked against the chunk's bytes), else the records are walked one by one. The fixed
31-byte header of every message is read in one vectorised gather. Nothing here keeps state, so
chunks are located on a thread pool (the codecs, the CRC and numpy release the GIL).
"""

from __future__ import annotations

import threading
import zlib
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from benchrig.errors import CorruptLog
from benchrig.record.framing import (
    KNOWN_OPCODES,
    MESSAGE_HEADER,
    OP_CHANNEL,
    OP_MESSAGE,
    OP_SCHEMA,
    ChannelRecord,
    ChunkRecord,
    Cursor,
    RecordDamaged,
    SchemaRecord,
    read_channel,
    read_schema,
    record_at,
)

try:  # the mcap package requires both codecs; import them the same guarded way it does
    import zstandard
except ImportError:  # pragma: no cover
    zstandard = None  # type: ignore[assignment]
try:
    import lz4.frame as lz4_frame
except ImportError:  # pragma: no cover
    lz4_frame = None

_MAX_CHUNK_BYTES = 1 << 30
_MAX_RATIO = 4096  # no honest chunk decompresses to more than this times its compressed size

#: The fixed fields at the start of every Message record, packed as they are on disk.
HEADER_DTYPE = np.dtype(
    [("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("log", "<u8"), ("pub", "<u8")]
)

Definition = SchemaRecord | ChannelRecord


class ChunkCache:
    """Decompressed chunks of one open log, the most recently used kept up to a byte budget.

    A log is located once when it is opened; its chunks' records are then read again only for
    the tables asked for. Beyond the budget the oldest are let go and decompressed again when
    needed, so a day-long log is read in bounded memory (its compressed chunks, the budget,
    and the tables built) instead of about five times its size decompressed.
    """

    def __init__(self, budget_bytes: int) -> None:
        self.budget_bytes = budget_bytes
        self.held_bytes = 0
        self.decompressed = 0  # chunks decompressed again after being let go
        self._held: OrderedDict[int, bytes] = OrderedDict()
        self._lock = threading.Lock()

    def keep(self, chunk: ChunkRecord, records: bytes) -> None:
        """Hold a chunk's records as the most recently used (letting the oldest go)."""
        with self._lock:
            if chunk.offset not in self._held:
                self.held_bytes += len(records)
            self._held[chunk.offset] = records
            self._held.move_to_end(chunk.offset)
            while self.held_bytes > self.budget_bytes and len(self._held) > 1:
                _, dropped = self._held.popitem(last=False)
                self.held_bytes -= len(dropped)

    def records(self, chunk: ChunkRecord) -> bytes:
        """A chunk's records, held or decompressed again (its CRC was checked when located)."""
        with self._lock:
            held = self._held.get(chunk.offset)
            if held is not None:
                self._held.move_to_end(chunk.offset)
                return held
        records = chunk_records(chunk, check_crc=False)
        self.decompressed += 1
        self.keep(chunk, records)
        return records


@dataclass(frozen=True)
class ChunkBuffer:
    """Where a block's bytes come from once its chunk may have been let go."""

    cache: ChunkCache
    chunk: ChunkRecord

    def records(self) -> bytes:
        """The chunk's decompressed records."""
        return self.cache.records(self.chunk)


@dataclass
class MessageBlock:
    """Messages of one channel from one chunk: payload ``buf[start:end]``, times in ns."""

    source: bytes | ChunkBuffer
    start: np.ndarray
    end: np.ndarray
    log_time: np.ndarray
    publish_time: np.ndarray
    sequence: np.ndarray

    @property
    def buf(self) -> bytes:
        """The bytes the payloads are in (a chunk's records, decompressed again if let go)."""
        source = self.source
        return source if isinstance(source, bytes) else source.records()

    @property
    def held_bytes(self) -> int:
        """Bytes held while the block is read: its chunk's records (or its own bytes)."""
        source = self.source
        return len(source) if isinstance(source, bytes) else source.chunk.uncompressed_size

    @property
    def held_key(self) -> int:
        """One key per chunk (blocks of one chunk share its bytes)."""
        source = self.source
        return id(source) if isinstance(source, bytes) else source.chunk.offset

    def messages(self) -> Iterator[tuple[int, int, int, bytes]]:
        """``(log_time_ns, publish_time_ns, sequence, payload)`` of each message, in order."""
        buf = self.buf
        for start, end, log_time, publish, seq in zip(
            self.start.tolist(),
            self.end.tolist(),
            self.log_time.tolist(),
            self.publish_time.tolist(),
            self.sequence.tolist(),
            strict=True,
        ):
            yield log_time, publish, seq, buf[start:end]


@dataclass
class ChunkContents:
    """What one chunk holds: its records, the definitions in it and its messages per channel."""

    records: bytes
    definitions: list[Definition] = field(default_factory=list)
    blocks: dict[int, MessageBlock] = field(default_factory=dict)

    @property
    def messages(self) -> int:
        """Messages in the chunk, every channel."""
        return sum(len(block.start) for block in self.blocks.values())


def decompress(compression: str, data: bytes | memoryview, size: int, offset: int) -> bytes:
    """A chunk's records; ``CorruptLog`` if they do not decompress to the size it declares."""
    if size > _MAX_CHUNK_BYTES or size > _MAX_RATIO * max(len(data), 1) + 4096:
        raise CorruptLog(offset, f"a chunk claiming an implausible {size} bytes uncompressed")
    try:
        if compression == "":
            out: bytes = bytes(data)
        elif compression == "zstd" and zstandard is not None:
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4" and lz4_frame is not None:
            out = lz4_frame.decompress(data)
        elif compression in ("zstd", "lz4"):  # pragma: no cover
            raise CorruptLog(offset, f"a {compression} chunk but its codec is not installed")
        else:
            raise CorruptLog(offset, f"a chunk with unknown compression {compression[:20]!r}")
    except CorruptLog:
        raise
    except Exception as err:  # the codecs raise their own error types on bad input
        raise CorruptLog(offset, f"a {compression} chunk that does not decompress ({err})") from err
    if len(out) != size:
        raise CorruptLog(offset, f"a chunk of {len(out)} bytes where its header says {size}")
    return out


def chunk_records(chunk: ChunkRecord, *, check_crc: bool = True) -> bytes:
    """Decompress and (unless the data CRC already vouched for it) CRC-check a chunk.

    Raises ``RecordDamaged``: the chunk's framing is sound, its contents are not.
    """
    try:
        records = decompress(
            chunk.compression, chunk.compressed, chunk.uncompressed_size, chunk.offset
        )
    except CorruptLog as err:
        raise RecordDamaged(chunk.offset, err.problem) from err
    if check_crc and chunk.crc and zlib.crc32(records) != chunk.crc:
        raise RecordDamaged(chunk.offset, "a chunk fails its CRC")
    return records


def headers(buf: bytes, offsets: np.ndarray) -> np.ndarray:
    """The fixed fields of the Message records at ``offsets`` (structured, ``HEADER_DTYPE``).

    The caller guarantees that every offset has a whole header's bytes after it.
    """
    windows = np.lib.stride_tricks.sliding_window_view(
        np.frombuffer(buf, dtype=np.uint8), MESSAGE_HEADER
    )
    fields: np.ndarray = windows[offsets].view(HEADER_DTYPE).reshape(len(offsets))
    return fields


def locate(
    chunk: ChunkRecord, indexes: list[np.ndarray], *, check_crc: bool = True
) -> ChunkContents:
    """Everything in one chunk: ``RecordDamaged`` if it does not decompress or fails its CRC,
    ``CorruptLog`` if its records are damaged."""
    contents = ChunkContents(chunk_records(chunk, check_crc=check_crc))
    records = contents.records
    located = _indexed_offsets(records, indexes, contents.definitions)
    if located is None:
        contents.definitions.clear()
        offsets = _walk_records(records, chunk.offset, contents.definitions)
        located = offsets, headers(records, offsets)
    offsets, header = located
    if len(offsets) == 0:
        return contents
    log_time = header["log"]
    spanned = chunk.start_ns or chunk.end_ns  # a writer may leave the span at zero
    if spanned and (int(log_time.min()) < chunk.start_ns or int(log_time.max()) > chunk.end_ns):
        raise CorruptLog(chunk.offset, "messages outside the time span in their chunk's header")
    contents.blocks = split_by_channel(records, offsets, header)
    return contents


def loose_message(data: bytes, pos: int, end: int) -> dict[int, MessageBlock]:
    """A Message record outside any chunk, as a block of one."""
    if end - pos < MESSAGE_HEADER:
        raise CorruptLog(pos, "a message record too short for its header")
    record = data[pos:end]
    offsets = np.zeros(1, dtype=np.int64)
    return split_by_channel(record, offsets, headers(record, offsets))


def split_by_channel(
    buf: bytes, offsets: np.ndarray, header: np.ndarray
) -> dict[int, MessageBlock]:
    """One ``MessageBlock`` per channel, each in the order of ``offsets``."""
    channels = header["ch"].astype(np.uint16)  # 16 bits: numpy's stable sort is a radix sort
    # Each field on its own first: reordering the packed 31-byte records is numpy's slow path.
    starts = offsets + MESSAGE_HEADER
    ends = starts + (header["len"].astype(np.int64) - (MESSAGE_HEADER - 9))
    log_time = header["log"].astype(np.uint64)
    publish = header["pub"].astype(np.uint64)
    sequence = header["seq"].astype(np.uint32)
    if bool(np.all(channels == channels[0])):
        bounds = [(int(channels[0]), 0, len(offsets))]
    else:
        order = np.argsort(channels, kind="stable")
        channels = channels[order]
        starts, ends = starts[order], ends[order]
        log_time, publish, sequence = log_time[order], publish[order], sequence[order]
        edges = np.flatnonzero(channels[1:] != channels[:-1]) + 1
        first = np.concatenate(([0], edges))
        last = np.concatenate((edges, [len(channels)]))
        bounds = list(zip(channels[first].tolist(), first.tolist(), last.tolist(), strict=True))
    return {
        channel: MessageBlock(
            buf, starts[a:b], ends[a:b], log_time[a:b], publish[a:b], sequence[a:b]
        )
        for channel, a, b in bounds
    }


def _indexed_offsets(
    records: bytes, indexes: list[np.ndarray], definitions: list[Definition]
) -> tuple[np.ndarray, np.ndarray] | None:
    """Message offsets and headers from the indexes if they account for every message."""
    if not indexes:
        return None
    offsets = np.sort(np.concatenate([entries[:, 1] for entries in indexes]).astype(np.int64))
    size = len(records)
    if len(offsets) == 0 or offsets[-1] > size - MESSAGE_HEADER or offsets[0] < 0:
        return None
    if np.any(np.diff(offsets) <= 0):
        return None
    header = headers(records, offsets)
    lengths = header["len"]
    ends = offsets + 9 + lengths.astype(np.int64)
    if (
        np.any(header["op"] != OP_MESSAGE)
        or np.any(lengths < MESSAGE_HEADER - 9)
        or np.any(lengths > size)
        or ends[-1] > size
        or np.any(ends[:-1] > offsets[1:])
    ):
        return None
    # The gaps between indexed messages must hold only schema and channel records.
    gap_starts = np.concatenate(([0], ends))
    gap_ends = np.concatenate((offsets, [size]))
    real = gap_starts < gap_ends
    for start, end in zip(gap_starts[real].tolist(), gap_ends[real].tolist(), strict=True):
        if not _definitions_only(records, start, end, definitions):
            return None
    return offsets, header


def _definitions_only(records: bytes, start: int, end: int, found: list[Definition]) -> bool:
    """Read the schema and channel records in ``records[start:end]``; False if any message."""
    pos = start
    while pos < end:
        if end - pos < 9:
            raise CorruptLog(pos, "a record header cut inside a chunk")
        opcode, stop = record_at(records, pos)
        if stop > end or opcode == OP_MESSAGE:
            return False
        found.append(_definition(records, opcode, pos, stop))
        pos = stop
    return True


def _walk_records(records: bytes, chunk_pos: int, found: list[Definition]) -> np.ndarray:
    """The plain scan: walk the chunk's records one by one (no usable message index)."""
    offsets: list[int] = []
    pos = 0
    end = len(records)
    while pos < end:
        if end - pos < 9:
            raise CorruptLog(chunk_pos, "a record header cut inside a chunk")
        opcode, stop = record_at(records, pos)
        if stop > end:
            raise CorruptLog(chunk_pos, "a record runs past the end of its chunk")
        if opcode != OP_MESSAGE:
            found.append(_definition(records, opcode, pos, stop))
        elif stop - pos < MESSAGE_HEADER:
            raise CorruptLog(chunk_pos, "a message record too short for its header")
        else:
            offsets.append(pos)
        pos = stop
    return np.asarray(offsets, dtype=np.int64)


def _definition(records: bytes, opcode: int, pos: int, stop: int) -> Definition:
    cursor = Cursor(records, pos + 9, stop)
    if opcode == OP_SCHEMA:
        return read_schema(cursor)
    if opcode == OP_CHANNEL:
        return read_channel(cursor)
    if opcode not in KNOWN_OPCODES:
        raise CorruptLog(pos, f"an unknown record opcode 0x{opcode:02x} inside a chunk")
    raise CorruptLog(pos, f"a record with opcode 0x{opcode:02x} inside a chunk")

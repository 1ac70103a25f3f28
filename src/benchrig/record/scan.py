"""One checking pass over an MCAP file held in memory, finished, cut short or damaged.

The stock ``mcap`` reader (1.6) opens a file without its footer too: ``NonSeekingReader``
with ``log_time_order=False`` yields every message of the complete chunks, then raises
``struct.error`` at the cut. What this scan adds is speed, facts and salvage: it locates every
message with numpy (about ten times the stock reader's rate, before any decoding), checks every
CRC the file carries, says what a cut or damage cost, and with ``salvage`` steps over damaged
records to the next readable chunk where the stock reader stops at the first one.

The walk over the top-level records is sequential and cheap (``framing``); the chunks are
decompressed and located afterwards on a thread pool (``chunks``); damage is raised or noted by
one policy (``salvage``), first damage in file order first.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from benchrig.errors import CorruptLog
from benchrig.record.chunks import (
    ChunkBuffer,
    ChunkCache,
    ChunkContents,
    MessageBlock,
    locate,
    loose_message,
)
from benchrig.record.framing import (
    KNOWN_OPCODES,
    MAGIC,
    OP_ATTACHMENT,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_SCHEMA,
    OP_STATISTICS,
    RECORD_PREFIX,
    AttachmentRecord,
    ChannelRecord,
    ChunkRecord,
    Cursor,
    RecordDamaged,
    SchemaRecord,
    Statistics,
    check_finished,
    check_magic,
    chunk_span,
    claims_finished,
    read_attachment,
    read_channel,
    read_chunk,
    read_message_index,
    read_schema,
    read_statistics,
    record_at,
)
from benchrig.record.salvage import ChunkInfo, Salvage

if TYPE_CHECKING:
    from concurrent.futures import Future, ThreadPoolExecutor

__all__ = [
    "MAGIC",
    "AttachmentRecord",
    "ChannelRecord",
    "ChunkInfo",
    "CorruptLog",
    "MessageBlock",
    "Scan",
    "SchemaRecord",
    "Statistics",
    "scan_bytes",
]

#: Smaller files are located in the calling thread (a pool would cost more than it saves).
_POOL_MIN_FILE_BYTES = 16 << 20
_POOL_MAX_WORKERS = 4
#: Decompressed chunk bytes an open log holds by default (``BENCHRIG_CHUNK_CACHE_MB``).
DEFAULT_CACHE_BYTES = 256 << 20
CACHE_ENV = "BENCHRIG_CHUNK_CACHE_MB"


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
    cache: ChunkCache = field(default_factory=lambda: ChunkCache(DEFAULT_CACHE_BYTES))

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


_Outcome = ChunkContents | CorruptLog


@dataclass
class _PendingChunk:
    """A chunk found by the walk, the message indexes that follow it, and once they are all
    read, its contents (or its damage), as a value or a future of the pool."""

    chunk: ChunkRecord
    indexes: list[np.ndarray] = field(default_factory=list)
    outcome: _Outcome | Future[_Outcome] | None = None


_Found = _PendingChunk | dict[int, MessageBlock]  # a chunk to locate, or loose messages


class _Scanner:
    def __init__(self, data: bytes, salvage: bool, cache_bytes: int) -> None:
        self.data = data
        self.salvage = Salvage(data, salvage)
        self.scan = Scan(
            file_bytes=len(data), problems=self.salvage.problems, cache=ChunkCache(cache_bytes)
        )
        self.window = 2  # chunks located ahead of the one taken (memory: that many at once)
        self.found: list[_Found] = []  # in file order
        self.pending: _PendingChunk | None = None  # the last chunk, still taking its indexes
        self.first = True  # no record read yet: the next must be the Header
        self.pool: ThreadPoolExecutor | None = None
        self.handlers: dict[int, Callable[[Cursor], None]] = {
            OP_HEADER: self._header,
            OP_SCHEMA: lambda cursor: self._define_top(read_schema(cursor), cursor.base),
            OP_CHANNEL: lambda cursor: self._define_top(read_channel(cursor), cursor.base),
            OP_MESSAGE: self._loose_message,
            OP_CHUNK: self._chunk,
            OP_MESSAGE_INDEX: self._message_index,
            OP_ATTACHMENT: lambda cursor: self.scan.attachments.append(read_attachment(cursor)),
            OP_METADATA: self._metadata,
            OP_STATISTICS: self._statistics,
            OP_DATA_END: self._data_end,
            OP_FOOTER: self._footer,
        }

    def run(self) -> Scan:
        data = self.data
        check_magic(data)
        finished = claims_finished(data)
        if finished and not self.salvage.enabled:
            self.scan.summary_crc_checked, self.scan.data_crc_checked = check_finished(data)
        workers = min(_POOL_MAX_WORKERS, os.cpu_count() or 1)
        if len(data) >= _POOL_MIN_FILE_BYTES and workers > 1:
            from concurrent.futures import ThreadPoolExecutor

            self.pool = ThreadPoolExecutor(workers, thread_name_prefix="benchrig-scan")
            self.window = 2 * workers
        try:
            self._walk(strict_end=finished and not self.salvage.enabled, finished=finished)
        except CorruptLog:
            self._take_found()  # damage inside an earlier chunk is the file's first problem
            raise
        finally:
            if self.pool is not None:
                self.pool.shutdown(wait=True, cancel_futures=True)
        self._check_consistency()
        return self.scan

    # ---------------------------------------------------------------- the walk

    def _walk(self, *, strict_end: bool, finished: bool) -> None:
        pos = len(MAGIC)
        while 0 <= pos < len(self.data):
            pos = self._step(pos, strict_end, finished)
        self._end_pending()
        self._take_found()
        if self.first:
            raise CorruptLog(len(MAGIC), "the file ends before its MCAP Header is complete")

    def _step(self, pos: int, strict_end: bool, finished: bool) -> int:
        """Read the record at ``pos``; the offset to go on from (-1: the walk is over)."""
        data = self.data
        if len(data) - pos < RECORD_PREFIX:
            if strict_end:
                raise CorruptLog(pos, "a record header cut by the end of the file")
            self._cut(pos, data[pos])
            return -1
        opcode, end = record_at(data, pos)
        if opcode not in KNOWN_OPCODES:
            resume = self._damaged(pos, f"an unknown record opcode 0x{opcode:02x}")
            self.first = self.first and resume < 0  # a readable chunk follows a damaged Header
            return resume
        if end > len(data):
            if strict_end:
                raise CorruptLog(pos, "a record runs past the end of the file")
            if finished and not self.first:  # salvaging a file that was finished: damage
                return self._damaged(pos, "a record runs past the end of the file")
            self._cut(pos, opcode)
            return -1
        if self.first and opcode != OP_HEADER:
            raise CorruptLog(pos, "the first record is not an MCAP Header")
        if not self.first and opcode == OP_HEADER:
            return self._damaged(pos, "a second Header record")
        self.first = False
        return self._read(opcode, pos, end)

    def _read(self, opcode: int, pos: int, end: int) -> int:
        if opcode != OP_MESSAGE_INDEX:
            self._end_pending()
        try:
            # Chunk, attachment and metadata indexes and summary offsets: the walk needs none.
            handler = self.handlers.get(opcode)
            if handler is not None:
                handler(Cursor(self.data, pos + RECORD_PREFIX, end))
        except RecordDamaged as err:
            self.salvage.record(err)
        except CorruptLog as err:
            return self._damaged(pos, err.problem, err.offset)
        self.scan.readable_bytes = end
        if opcode != OP_FOOTER:
            return end
        if self.data[end:] != MAGIC:
            raise CorruptLog(end, "the footer is not followed by the closing MCAP magic")
        self.scan.finished = True
        self.scan.readable_bytes = len(self.data)
        return -1

    def _damaged(self, pos: int, problem: str, offset: int | None = None) -> int:
        """Framing damage: raise, or note it and go on at the next readable chunk."""
        if self.pending is not None:  # its indexes may be what is damaged: walk it instead
            self.pending.indexes.clear()
            self._end_pending()
        return self.salvage.framing(pos, problem, offset)

    def _cut(self, pos: int, opcode: int | None) -> None:
        """The file ends inside the record at ``pos``: note what the cut record would hold."""
        self.scan.cut_record_opcode = opcode
        span = chunk_span(self.data, pos) if opcode == OP_CHUNK else None
        if span is not None and span[0] <= span[1]:
            (
                self.scan.cut_chunk_start_ns,
                self.scan.cut_chunk_end_ns,
                self.scan.cut_chunk_uncompressed_bytes,
            ) = span

    # ---------------------------------------------------------------- records

    def _header(self, cursor: Cursor) -> None:
        self.scan.profile = cursor.string()
        self.scan.library = cursor.string()

    def _footer(self, cursor: Cursor) -> None:
        cursor.need(20)  # summary start, summary offset start, summary CRC (checked up front)

    def _define_top(self, record: SchemaRecord | ChannelRecord, at: int) -> None:
        """A top-level definition: the chunks before it define first (file order)."""
        self._take_found()
        self._define(record, at)

    def _define(self, record: SchemaRecord | ChannelRecord, at: int) -> None:
        """Register a schema or channel; the same id twice must mean the same record."""
        if isinstance(record, SchemaRecord):
            _register(self.scan.schemas, record, "schemas", at)
        else:
            _register(self.scan.channels, record, "channels", at)

    def _loose_message(self, cursor: Cursor) -> None:
        self.found.append(loose_message(self.data, cursor.base - RECORD_PREFIX, cursor.end))

    def _chunk(self, cursor: Cursor) -> None:
        self.pending = _PendingChunk(read_chunk(cursor, cursor.base - RECORD_PREFIX))
        self.found.append(self.pending)

    def _message_index(self, cursor: Cursor) -> None:
        _, entries = read_message_index(cursor)
        if self.pending is not None:
            self.pending.indexes.append(entries)

    def _metadata(self, cursor: Cursor) -> None:
        name = cursor.string()
        self.scan.metadata.append((name, cursor.string_map()))

    def _statistics(self, cursor: Cursor) -> None:
        self.scan.statistics = read_statistics(cursor)

    def _data_end(self, cursor: Cursor) -> None:
        crc = cursor.u32()
        if crc and not self.scan.data_crc_checked:
            if zlib.crc32(memoryview(self.data)[: cursor.base - RECORD_PREFIX]) != crc:
                raise RecordDamaged(0, "the data section fails its CRC: the file was altered")
            self.scan.data_crc_checked = True

    # ---------------------------------------------------------------- chunk contents

    def _end_pending(self) -> None:
        """The pending chunk has all its indexes: locate it (on the pool, if there is one)."""
        item, self.pending = self.pending, None
        if item is None:
            return
        check_crc = not self.scan.data_crc_checked  # the data CRC already covers every chunk
        if self.pool is None:
            item.outcome = _attempt(item, check_crc)
        else:
            item.outcome = self.pool.submit(_attempt, item, check_crc)
        self._take_ready()

    def _take_ready(self) -> None:
        """Take the oldest chunks while more than ``window`` wait: a long file is never held
        decompressed whole (a chunk's damage raised here is the first in file order)."""
        while len(self.found) > self.window:
            item = self.found.pop(0)
            try:
                self._take_item(item)
            except CorruptLog:
                self.found.clear()  # what follows the first damage is not read
                raise

    def _take_found(self) -> None:
        """Take what the chunks located so far hold, in file order."""
        self._end_pending()
        found, self.found = self.found, []
        for item in found:
            self._take_item(item)

    def _take_item(self, item: _Found) -> None:
        if isinstance(item, dict):
            self._add_blocks(item)
            return
        outcome = item.outcome
        if outcome is None:  # pragma: no cover - every chunk in found has ended
            raise RuntimeError("a chunk was taken before it was located")
        if not isinstance(outcome, ChunkContents | CorruptLog):
            outcome = outcome.result()  # a future of the pool
        self._take_chunk(item.chunk, outcome)

    def _take_chunk(self, chunk: ChunkRecord, outcome: ChunkContents | CorruptLog) -> None:
        if isinstance(outcome, RecordDamaged):
            self.scan.chunks.append(self.salvage.unreadable_chunk(chunk, outcome))
            return
        try:
            if isinstance(outcome, CorruptLog):
                raise outcome
            for definition in outcome.definitions:
                self._define(definition, chunk.offset)
        except CorruptLog as err:
            self.scan.chunks.append(self.salvage.damaged_chunk(chunk, err))
            return
        self.scan.cache.keep(chunk, outcome.records)
        source = ChunkBuffer(self.scan.cache, chunk)
        for block in outcome.blocks.values():
            block.source = source
        self._add_blocks(outcome.blocks)
        self.scan.chunks.append(
            ChunkInfo(
                chunk.offset,
                chunk.record_bytes,
                chunk.start_ns,
                chunk.end_ns,
                outcome.messages,
                len(outcome.records),
                ok=True,
            )
        )

    def _add_blocks(self, blocks: dict[int, MessageBlock]) -> None:
        for channel, block in blocks.items():
            self.scan.blocks.setdefault(channel, []).append(block)

    # ---------------------------------------------------------------- whole-file checks

    def _check_consistency(self) -> None:
        self._drop_orphans()
        scan = self.scan
        for channel in scan.channels.values():
            if channel.id in scan.blocks and channel.schema_id not in (0, *scan.schemas):
                self.salvage.problem(
                    f"channel {channel.topic!r} names schema {channel.schema_id}, not in the file"
                )
        stats = scan.statistics
        if stats is None or not scan.finished or scan.problems:
            return
        counts = {channel: _count(blocks) for channel, blocks in scan.blocks.items()}
        expected = {ch: n for ch, n in stats.channel_message_counts.items() if n}
        if stats.message_count != scan.message_count or (expected and expected != counts):
            self.salvage.problem(
                f"the summary counts {stats.message_count} messages, the chunks hold "
                f"{scan.message_count}"
            )

    def _drop_orphans(self) -> None:
        """Messages on a channel that has no Channel record cannot be read: drop them."""
        scan = self.scan
        for channel_id in [c for c in scan.blocks if c not in scan.channels]:
            count = _count(scan.blocks[channel_id])
            self.salvage.problem(
                f"{count} messages on channel {channel_id}, which has no Channel record"
            )
            scan.orphan_messages += count
            del scan.blocks[channel_id]


_Record = TypeVar("_Record", SchemaRecord, ChannelRecord)


def _register(table: dict[int, _Record], record: _Record, kind: str, at: int) -> None:
    known = table.get(record.id)
    if known is not None and known != record:
        raise CorruptLog(at, f"two different {kind} with id {record.id}")
    table[record.id] = record


def _count(blocks: Iterable[MessageBlock]) -> int:
    return sum(len(block.start) for block in blocks)


def _attempt(item: _PendingChunk, check_crc: bool) -> ChunkContents | CorruptLog:
    """Locate one chunk; its damage is returned (to be raised or noted in file order)."""
    try:
        return locate(item.chunk, item.indexes, check_crc=check_crc)
    except CorruptLog as err:
        return err


def scan_bytes(data: bytes, *, salvage: bool = False, cache_bytes: int | None = None) -> Scan:
    """Scan a whole MCAP file held in memory; raises ``CorruptLog`` on damage unless salvaging.

    The located chunks stay decompressed up to ``cache_bytes`` (default: the
    ``BENCHRIG_CHUNK_CACHE_MB`` environment variable, else 256 MB); past that the tables read
    them again (bounded memory for day-long logs)."""
    if cache_bytes is None:
        named = os.environ.get(CACHE_ENV, "")
        cache_bytes = int(float(named) * (1 << 20)) if named else DEFAULT_CACHE_BYTES
    return _Scanner(data, salvage, cache_bytes).run()

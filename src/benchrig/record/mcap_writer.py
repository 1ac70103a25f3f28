"""An MCAP writer whose message path is one ``struct`` pack and two appends per message.

python-mcap's ``Writer.add_message`` builds a record object and writes it field by field
(~4 µs a message in pure Python): the recorder's budget for encoding and writing a CAN frame
together. This writer lays out the same file (the header, metadata and attachments as they
come, schemas and channels inside the chunk where they are first used, chunks with their
message indexes, data-end with the data section's CRC, then the summary: schemas, channels,
statistics, chunk, attachment and metadata indexes, summary offsets, footer with its CRC), so
the stock readers, ``benchrig.record.scan`` and ``mcap`` tools read it alike. Messages go into
a ``bytearray`` chunk; each channel's index is an ``array`` of (log time, offset) pairs,
written as one block when the chunk closes. The rare records use python-mcap's record classes.
"""

from __future__ import annotations

import struct
import sys
import zlib
from array import array
from collections import defaultdict
from collections.abc import Callable
from typing import IO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, length, channel id, sequence, log, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8
_CHUNK_HEAD = struct.Struct("<BQQQQI")  # opcode, length, start, end, uncompressed size, crc
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, records length
_SWAP = sys.byteorder != "little"
_COMPRESSORS: dict[str, Callable[[bytes], bytes]] = {
    "zstd": zstandard.compress,
    "": lambda data: data,
}


def _lz4(data: bytes) -> bytes:
    import lz4.frame

    return bytes(lz4.frame.compress(data))


_COMPRESSORS["lz4"] = _lz4


def _end(builder: RecordBuilder) -> bytes:
    return bytes(builder.end())  # type: ignore[no-untyped-call]


def _encoded(record: McapRecord) -> bytes:
    """One record as bytes (python-mcap's own encoding of it)."""
    builder = RecordBuilder()
    record.write(builder)
    return _end(builder)


class McapWriter:
    """Writes one MCAP file to ``stream``: the subset of ``mcap.writer.Writer``'s API that the
    recorder uses, with a fast ``add_message``. ``compression``: ``"zstd"``, ``"lz4"`` or
    ``""``; data-section and chunk CRCs are always written."""

    def __init__(
        self, stream: IO[bytes], *, chunk_size: int = 1024 * 1024, compression: str = "zstd"
    ) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        self._compression = compression
        self._compress = _COMPRESSORS[compression]
        self._crc = 0
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        #: The summary's chunk indexes, encoded as each chunk closes (~200 bytes a chunk, where
        #: record objects would hold ~1 kB: 115 MB over an 8-hour run at four chunks a second).
        self._chunk_indexes = bytearray()
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: defaultdict[int, int] = defaultdict(int)
        self._statistics = Statistics(
            attachment_count=0,
            channel_count=0,
            channel_message_counts=self._counts,
            chunk_count=0,
            message_count=0,
            metadata_count=0,
            message_start_time=0,
            message_end_time=0,
            schema_count=0,
        )
        self._new_chunk()

    # ---------------------------------------------------------------- records outside chunks

    def _write(self, data: bytes | bytearray) -> None:
        self._crc = zlib.crc32(data, self._crc)
        self._stream.write(data)

    def _record(self, record: McapRecord) -> int:
        data = _encoded(record)
        self._write(data)
        return len(data)

    def start(self, profile: str = "", library: str = "") -> None:
        """The magic and the header."""
        self._write(MAGIC)
        self._record(Header(profile, library))

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (after closing the chunk in progress, to keep the order)."""
        self._finish_chunk()
        offset = self._stream.tell()
        length = self._record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self._statistics.metadata_count += 1

    def add_attachment(
        self, create_time: int, log_time: int, name: str, media_type: str, data: bytes
    ) -> None:
        """An attachment record (after closing the chunk in progress)."""
        self._finish_chunk()
        offset = self._stream.tell()
        record = Attachment(
            create_time=create_time, log_time=log_time, name=name, media_type=media_type, data=data
        )
        length = self._record(record)
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                create_time=create_time,
                log_time=log_time,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )
        self._statistics.attachment_count += 1

    # ---------------------------------------------------------------- the chunk

    def _new_chunk(self) -> None:
        self._chunk = bytearray()
        self._index: dict[int, array[int]] = {}
        self._start = 1 << 64
        self._end = -1

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A schema, written into the chunk in progress; its id."""
        schema_id = len(self._schemas) + 1
        schema = Schema(id=schema_id, data=data, encoding=encoding, name=name)
        self._schemas[schema_id] = schema
        self._statistics.schema_count += 1
        self._into_chunk(schema)
        return schema_id

    def register_channel(
        self,
        topic: str,
        message_encoding: str,
        schema_id: int,
        metadata: dict[str, str] | None = None,
    ) -> int:
        """A channel, written into the chunk in progress; its id."""
        channel_id = len(self._channels) + 1
        channel = Channel(
            id=channel_id,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata or {}),
        )
        self._channels[channel_id] = channel
        self._statistics.channel_count += 1
        self._into_chunk(channel)
        return channel_id

    def _into_chunk(self, record: McapRecord) -> None:
        self._chunk += _encoded(record)

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        """One message record into the chunk in progress (closed once past ``chunk_size``)."""
        chunk = self._chunk
        offset = len(chunk)
        chunk += _MESSAGE.pack(
            Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, sequence, log_time, publish_time
        )
        chunk += data
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = array("Q")
        index.append(log_time)
        index.append(offset)
        if log_time < self._start:  # noqa: PLR1730 (a comparison is cheaper than min())
            self._start = log_time
        if log_time > self._end:  # noqa: PLR1730
            self._end = log_time
        if len(chunk) > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        """Write the chunk in progress and its message indexes (nothing if it has no message)."""
        if not self._index:
            return
        data = bytes(self._chunk)
        compressed = self._compress(data)
        name = self._compression.encode()
        offset = self._stream.tell()
        body = 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(compressed)
        head = _CHUNK_HEAD.pack(
            Opcode.CHUNK, body, self._start, self._end, len(data), zlib.crc32(data)
        )
        self._write(head + struct.pack("<I", len(name)) + name + struct.pack("<Q", len(compressed)))
        self._write(compressed)
        chunk_length = 1 + 8 + body
        index_start = offset + chunk_length
        offsets: dict[int, int] = {}
        blocks = bytearray()
        messages = 0
        for channel_id, entries in self._index.items():
            offsets[channel_id] = index_start + len(blocks)
            if _SWAP:
                entries.byteswap()
            raw = entries.tobytes()
            blocks += _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(raw), channel_id, len(raw))
            blocks += raw
            count = len(entries) // 2
            self._counts[channel_id] += count
            messages += count
        self._write(blocks)
        stats = self._statistics
        stats.message_start_time = (
            self._start if stats.message_count == 0 else min(stats.message_start_time, self._start)
        )
        stats.message_end_time = max(stats.message_end_time, self._end)
        stats.message_count += messages
        stats.chunk_count += 1
        self._chunk_indexes += _encoded(
            ChunkIndex(
                message_start_time=self._start,
                message_end_time=self._end,
                chunk_start_offset=offset,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=len(blocks),
                compression=self._compression,
                compressed_size=len(compressed),
                uncompressed_size=len(data),
            )
        )
        self._new_chunk()

    def flush(self) -> None:
        """Close the chunk in progress (if it holds a message) and flush the stream."""
        self._finish_chunk()
        self._stream.flush()

    # ---------------------------------------------------------------- the end

    def finish(self) -> None:
        """The last chunk, data end, the summary and the footer (the stream stays open)."""
        self._finish_chunk()
        self._record(DataEnd(self._crc))
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        groups: list[tuple[Opcode, list[McapRecord] | bytearray]] = [
            (Opcode.SCHEMA, [*self._schemas.values()]),
            (Opcode.CHANNEL, [*self._channels.values()]),
            (Opcode.STATISTICS, [self._statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, [*self._attachment_indexes]),
            (Opcode.METADATA_INDEX, [*self._metadata_indexes]),
        ]
        offsets: list[SummaryOffset] = []
        for opcode, records in groups:
            group_start = builder.count
            if isinstance(records, bytearray):
                builder.write(records)
            else:
                for record in records:
                    record.write(builder)
            offsets.append(
                SummaryOffset(opcode, summary_start + group_start, builder.count - group_start)
            )
        offset_start = summary_start + builder.count
        for summary_offset in offsets:
            summary_offset.write(builder)
        summary = _end(builder)
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, offset_start), crc
        )
        self._stream.write(summary)
        footer = Footer(
            summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc
        )
        self._stream.write(_encoded(footer))
        self._stream.write(MAGIC)

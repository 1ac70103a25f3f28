"""Write a finished copy (summary, indexes, footer) of a log that was cut short or damaged.

Everything readable is copied byte-for-byte: metadata, attachments, schemas, channels and every
message of every complete, intact chunk, in log-time order. A ``benchrig.recovery`` metadata
record says where the copy came from and what could not be read.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from benchrig.errors import LogError
from benchrig.files import temporary_beside
from benchrig.record.reader import BenchLog, open_log

if TYPE_CHECKING:
    from mcap.writer import Writer


@dataclass(frozen=True)
class RecoveryReport:
    """What ``recover`` copied and what it could not."""

    source: str
    out: str
    messages: int
    channels: int
    attachments: int
    metadata_records: int
    source_finished: bool
    unreadable_bytes: int
    damaged_chunks: int
    problems: list[str]

    @property
    def lossless(self) -> bool:
        """The source was a finished, undamaged file: the copy holds all of it."""
        return self.source_finished and not self.damaged_chunks and not self.problems

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready form."""
        return {**asdict(self), "lossless": self.lossless}


def recover(
    path: str | os.PathLike[str], out: str | os.PathLike[str], *, overwrite: bool = False
) -> RecoveryReport:
    """Copy what is readable of ``path`` into a finished MCAP file ``out`` (written atomically)."""
    source = Path(path)
    target = Path(out)
    if target.exists() and not overwrite:
        raise LogError(
            f"{target}: exists already; choose another output path, or overwrite with --force"
        )
    if target.exists() and target.resolve() == source.resolve():
        raise LogError(f"{target}: the output must not be the log being recovered")
    from mcap.writer import CompressionType, Writer  # the writer only when writing

    log = open_log(source, salvage=True)
    scan = log.scan
    integrity = log.integrity
    problems = list(integrity.problems)
    if scan.orphan_messages:
        problems.append(f"{scan.orphan_messages} messages without a channel record were left out")

    temp_name = temporary_beside(target)
    written = 0
    try:
        with temp_name.open("wb") as stream:
            writer = Writer(stream, compression=CompressionType.ZSTD, enable_data_crcs=True)
            writer.start(
                profile=scan.profile, library=f"benchrig log recover (from: {scan.library})"
            )
            for name, record in scan.metadata:
                writer.add_metadata(name, record)
            writer.add_metadata(
                "benchrig.recovery",
                {
                    "source": str(source),
                    "source_bytes": str(scan.file_bytes),
                    "source_finished": "true" if scan.finished else "false",
                    "unreadable_bytes": str(integrity.unreadable_bytes),
                    "damaged_chunks": str(integrity.damaged_chunks),
                    "last_complete_chunk_end_ns": str(integrity.last_complete_chunk_end_ns or ""),
                    "lost_span_s": ""
                    if integrity.lost_span_s is None
                    else repr(integrity.lost_span_s),
                    "problems": json.dumps(problems),
                    "recovered_ns": str(time.time_ns()),
                },
            )
            for attachment in scan.attachments:
                writer.add_attachment(
                    attachment.create_time_ns,
                    attachment.log_time_ns,
                    attachment.name,
                    attachment.media_type,
                    attachment.data,
                )
            written = _copy_messages(writer, log)
            writer.finish()  # type: ignore[no-untyped-call]
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temp_name, target)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise
    return RecoveryReport(
        source=str(source),
        out=str(target),
        messages=written,
        channels=len(log.channels),
        attachments=len(scan.attachments),
        metadata_records=len(scan.metadata) + 1,
        source_finished=scan.finished,
        unreadable_bytes=integrity.unreadable_bytes,
        damaged_chunks=integrity.damaged_chunks,
        problems=problems,
    )


def _copy_messages(writer: Writer, log: BenchLog) -> int:
    """Register the schemas and channels in use and copy every message, in log-time order."""
    scan = log.scan
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    for channel_id, channel in sorted(scan.channels.items()):
        schema_id = 0
        if channel.schema_id:
            schema = scan.schemas.get(channel.schema_id)
            if schema is not None:
                if channel.schema_id not in schema_ids:
                    schema_ids[channel.schema_id] = writer.register_schema(
                        schema.name, schema.encoding, schema.data
                    )
                schema_id = schema_ids[channel.schema_id]
        channel_ids[channel_id] = writer.register_channel(
            channel.topic, channel.message_encoding, schema_id, channel.metadata
        )
    entries: list[tuple[np.ndarray, int, list[tuple[int, int, int, bytes]]]] = []
    for channel_id in sorted(scan.blocks):
        if channel_id not in channel_ids:
            continue
        rows = [
            (log_time, publish, seq, bytes(payload))
            for block in scan.blocks[channel_id]
            for log_time, publish, seq, payload in block.messages()
        ]
        times = np.asarray([row[0] for row in rows], dtype=np.uint64)
        entries.append((times, channel_ids[channel_id], rows))
    if not entries:
        return 0
    times = np.concatenate([entry[0] for entry in entries])
    which = np.concatenate([np.full(len(entry[0]), i) for i, entry in enumerate(entries)])
    index = np.concatenate([np.arange(len(entry[0])) for entry in entries])
    order = np.argsort(times, kind="stable")
    add = writer.add_message
    for i, j in zip(which[order].tolist(), index[order].tolist(), strict=True):
        _, channel, rows = entries[i]
        log_time, publish, seq, payload = rows[j]
        add(channel, log_time, payload, publish, seq)
    return len(order)

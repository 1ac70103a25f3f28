"""Open a benchrig log (finished or cut short) as tables, metadata, attachments and integrity.

``open_log(path)`` reads the file once, checks it, and builds each channel's DataFrame on first
use. A log cut short opens with every complete chunk and says what was lost; a damaged file
raises ``LogError`` (``salvage=True`` skips damaged chunks instead and reports them).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import pyarrow as pa

from benchrig.errors import LogError
from benchrig.record import cdr, schemas
from benchrig.record.cdr_tables import cdr_table
from benchrig.record.columns import Columns
from benchrig.record.scan import (
    MAGIC,
    AttachmentRecord,
    ChannelRecord,
    CorruptLog,
    MessageBlock,
    Scan,
    scan_bytes,
)
from benchrig.record.tables import (
    META_COLUMNS,
    PayloadError,
    channel_columns,
    channel_frame,
    json_table,
    raw_table,
)

if TYPE_CHECKING:
    import pandas as pd

Attachment = AttachmentRecord
T = TypeVar("T")


@dataclass(frozen=True)
class ChannelInfo:
    """One topic of the log: its schema, how many messages and when."""

    topic: str
    schema_name: str
    message_encoding: str
    message_count: int
    first_ns: int | None
    last_ns: int | None

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message, s."""
        if self.first_ns is None or self.last_ns is None:
            return 0.0
        return (self.last_ns - self.first_ns) / 1e9

    @property
    def rate_hz(self) -> float | None:
        """Mean message rate, Hz (None with fewer than two messages or no time between them)."""
        if self.message_count < 2 or self.duration_s <= 0:
            return None
        return (self.message_count - 1) / self.duration_s


@dataclass(frozen=True)
class Integrity:
    """What the file holds and what it lost, said plainly."""

    finished: bool
    truncated: bool
    file_bytes: int
    readable_bytes: int
    unreadable_bytes: int
    chunks: int
    messages: int
    last_complete_chunk_end_ns: int | None
    cut_chunk_start_ns: int | None
    cut_chunk_end_ns: int | None
    lost_span_s: float | None
    lost_messages_estimate: int | None
    missing_messages: dict[str, int]
    dropped_by_recorder: int | None
    damaged_chunks: int
    data_crc_checked: bool
    summary_crc_checked: bool
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Finished, checked, nothing missing, nothing dropped."""
        return (
            self.finished
            and not self.problems
            and not self.missing_messages
            and not self.dropped_by_recorder
            and not self.damaged_chunks
        )

    def describe(self) -> list[str]:
        """The integrity findings in words, one line each (empty when all is well)."""
        lines: list[str] = []
        if self.truncated:
            line = (
                f"log cut short: no footer; {self.unreadable_bytes} bytes after the last "
                f"complete record are unreadable"
            )
            if self.last_complete_chunk_end_ns is not None:
                line += f"; data is complete up to {_iso(self.last_complete_chunk_end_ns)}"
            if self.lost_span_s is not None:
                line += f"; the cut chunk spanned {self.lost_span_s:.3f} s"
            if self.lost_messages_estimate is not None:
                line += f" (about {self.lost_messages_estimate} messages)"
            lines.append(line + "; anything not yet flushed when the writer stopped is lost too")
        if self.dropped_by_recorder:
            lines.append(f"the recorder dropped {self.dropped_by_recorder} messages (queue full)")
        for topic, count in sorted(self.missing_messages.items()):
            lines.append(f"{count} messages missing on {topic} (gaps in the sequence numbers)")
        if self.damaged_chunks:
            lines.append(f"{self.damaged_chunks} damaged chunks skipped")
        lines.extend(self.problems)
        return lines

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready form."""
        return {**asdict(self), "ok": self.ok}


def _none_if_nan(value: object) -> object:
    """None for a missing number (NaN), as for any other missing value."""
    return None if isinstance(value, float) and math.isnan(value) else value


def _iso(ns: int) -> str:
    import pandas as pd  # only for a log cut short

    return str(pd.Timestamp(ns, unit="ns", tz="UTC").isoformat())


class BenchLog:
    """A log opened for reading: ``tables[topic]`` (lazy DataFrames), metadata, attachments."""

    def __init__(self, path: Path, scan: Scan) -> None:
        self.path = path
        self._scan = scan
        self.profile = scan.profile
        self.library = scan.library
        self.metadata: dict[str, dict[str, str]] = {}
        for name, record in scan.metadata:
            self.metadata.setdefault(name, {}).update(record)
        self.attachments: dict[str, Attachment] = {a.name: a for a in scan.attachments}
        self._by_topic: dict[str, list[int]] = {}
        for channel_id in sorted(scan.blocks):
            channel = scan.channels[channel_id]
            self._by_topic.setdefault(channel.topic, []).append(channel_id)
        for channel_id, channel in sorted(scan.channels.items()):
            ids = self._by_topic.setdefault(channel.topic, [])
            if channel_id not in ids:
                ids.append(channel_id)
        self.channels: dict[str, ChannelInfo] = {
            topic: self._channel_info(topic) for topic in sorted(self._by_topic)
        }
        self._frames: dict[str, pd.DataFrame] = {}
        self._columns: dict[str, Columns] = {}
        self.tables: Mapping[str, pd.DataFrame] = _Tables(self)
        self.integrity = self._integrity()

    # ---------------------------------------------------------------- tables

    @property
    def topics(self) -> list[str]:
        """Every topic with a channel in the log, sorted."""
        return list(self.channels)

    def table(self, topic: str, *, cache: bool = True) -> pd.DataFrame:
        """The DataFrame of one topic (built on first use, then cached; ``cache=False`` for a
        pass over every topic that needs each table once, such as an export: memory then
        holds one table at a time)."""
        frame = self._frames.get(topic)
        if frame is None:
            frame = self._build(topic, channel_frame)
            if cache:
                self._frames[topic] = frame
        return frame

    def columns(self, topic: str) -> Columns:
        """The rows and columns of ``table(topic)`` as numpy arrays, without pandas (cached)."""
        found = self._columns.get(topic)
        if found is None:
            found = self._columns[topic] = self._build(topic, channel_columns)
        return found

    def _build(self, topic: str, make: Callable[[list[MessageBlock], pa.Table], T]) -> T:
        """One topic's payload columns of every channel, made into a table by ``make``."""
        if topic not in self._by_topic:
            raise KeyError(f"no topic {topic!r} in {self.path}; topics: {', '.join(self.topics)}")
        blocks: list[MessageBlock] = []
        tables: list[pa.Table] = []
        for channel_id in self._by_topic[topic]:  # one per encoding the topic was written in
            found = self._scan.blocks.get(channel_id, [])
            blocks += found
            try:
                tables.append(self._payload_table(self._scan.channels[channel_id], found))
            except PayloadError as err:
                raise LogError(f"{self.path}: topic {topic}: {err}") from err
        try:
            table = tables[0] if len(tables) == 1 else _concat_tables(tables)
            return make(blocks, table)
        except PayloadError as err:
            raise LogError(f"{self.path}: topic {topic}: {err}") from err

    def log_times_ns(self, topic: str) -> np.ndarray:
        """Log times of one topic in ns, sorted, without decoding its payloads."""
        parts = [block.log_time for block in self._blocks(topic)]
        if not parts:
            return np.empty(0, dtype=np.int64)
        return np.sort(np.concatenate(parts).astype(np.int64), kind="stable")

    def messages(self, topic: str) -> list[dict[str, Any]]:
        """The payloads of a (small) topic as dicts, in log-time order."""
        found = self.columns(topic)
        payload = [name for name in found.names if name not in META_COLUMNS]
        values = [[_none_if_nan(v) for v in found.objects(name)] for name in payload]
        return [dict(zip(payload, row, strict=True)) for row in zip(*values, strict=True)]

    def iter_raw(self, topic: str) -> Iterator[tuple[int, int, int, bytes]]:
        """``(log_time_ns, publish_time_ns, sequence, payload)`` in file order (for copying)."""
        for block in self._blocks(topic):
            yield from block.messages()

    def schema(self, topic: str) -> dict[str, Any] | None:
        """The JSON schema of a topic's columns: as stored in the log, or for a topic written
        as CDR with one of benchrig's ros2msg schemas, the JSON schema it stands for."""
        schema_id = self._scan.channels[self._by_topic[topic][0]].schema_id
        record = self._scan.schemas.get(schema_id)
        ours = schemas.CDR_SCHEMAS.get(record.name) if record is not None else None
        if ours is not None and record is not None and record.encoding == cdr.SCHEMA_ENCODING:
            return ours.json_schema
        return self._json_schema(schema_id)

    @property
    def scan(self) -> Scan:
        """The raw scan (schemas, channels, chunks): for recovery and tools."""
        return self._scan

    # ---------------------------------------------------------------- summary

    @property
    def message_count(self) -> int:
        """Messages in the log, every topic."""
        return sum(info.message_count for info in self.channels.values())

    @property
    def start_ns(self) -> int | None:
        """Log time of the first message."""
        firsts = [i.first_ns for i in self.channels.values() if i.first_ns is not None]
        return min(firsts) if firsts else None

    @property
    def end_ns(self) -> int | None:
        """Log time of the last message."""
        lasts = [i.last_ns for i in self.channels.values() if i.last_ns is not None]
        return max(lasts) if lasts else None

    @property
    def duration_s(self) -> float:
        """From the first to the last message, s."""
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    @property
    def statistics(self) -> dict[str, Any]:
        """Counts and times, from the scan (the summary's Statistics were checked against it)."""
        return {
            "message_count": self.message_count,
            "chunk_count": len(self._scan.chunks),
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "duration_s": self.duration_s,
            "channel_message_counts": {t: i.message_count for t, i in self.channels.items()},
            "summary_present": self._scan.statistics is not None,
        }

    # ---------------------------------------------------------------- internals

    def _blocks(self, topic: str) -> list[MessageBlock]:
        return [
            block
            for cid in self._by_topic.get(topic, [])
            for block in self._scan.blocks.get(cid, [])
        ]

    def _payload_table(self, channel: ChannelRecord, blocks: list[MessageBlock]) -> pa.Table:
        """The payload columns of a channel, by its message encoding: JSON, the flat CDR of
        benchrig's high-rate topics (any flat ros2msg schema), else the raw bytes."""
        if channel.message_encoding == schemas.MESSAGE_ENCODING:
            return json_table(blocks, self._json_schema(channel.schema_id))
        layout = self._cdr_layout(channel.schema_id)
        if channel.message_encoding == cdr.MESSAGE_ENCODING and layout is not None:
            ours = schemas.CDR_SCHEMAS.get(layout.name)
            order = list(ours.json_schema["properties"]) if ours is not None else []
            return cdr_table(blocks, layout, order)
        return raw_table(blocks)

    def _cdr_layout(self, schema_id: int) -> cdr.CdrLayout | None:
        record = self._scan.schemas.get(schema_id)
        if record is None or record.encoding != cdr.SCHEMA_ENCODING:
            return None
        try:
            return cdr.parse_layout(record.name, record.data.decode())
        except (UnicodeDecodeError, cdr.UnsupportedSchema):
            return None

    def _json_schema(self, schema_id: int) -> dict[str, Any] | None:
        record = self._scan.schemas.get(schema_id)
        if record is None or record.encoding != schemas.SCHEMA_ENCODING:
            return None
        try:
            parsed = json.loads(record.data)
        except ValueError:
            return None
        return parsed if isinstance(parsed, dict) else None

    def _channel_info(self, topic: str) -> ChannelInfo:
        blocks = self._blocks(topic)
        channel = self._scan.channels[self._by_topic[topic][0]]
        schema = self._scan.schemas.get(channel.schema_id)
        count = sum(len(block.start) for block in blocks)
        firsts = [int(block.log_time.min()) for block in blocks if len(block.start)]
        lasts = [int(block.log_time.max()) for block in blocks if len(block.start)]
        return ChannelInfo(
            topic=topic,
            schema_name=schema.name if schema is not None else "",
            message_encoding=channel.message_encoding,
            message_count=count,
            first_ns=min(firsts) if firsts else None,
            last_ns=max(lasts) if lasts else None,
        )

    def _missing(self) -> dict[str, int]:
        """Per topic, sequence numbers never seen between the lowest and highest."""
        missing: dict[str, int] = {}
        for topic in self._by_topic:
            parts = [block.sequence for block in self._blocks(topic)]
            if not parts:
                continue
            sequence = np.concatenate(parts).astype(np.int64)
            span = int(sequence.max()) - int(sequence.min()) + 1
            increasing = len(sequence) < 2 or bool(np.all(np.diff(sequence) > 0))
            gaps = span - (len(sequence) if increasing else len(np.unique(sequence)))
            if 0 < gaps < 1 << 31:  # a wrap-around of the 32-bit counter is not a gap
                missing[topic] = gaps
        return missing

    def _dropped(self) -> int | None:
        recorder = self.metadata.get("benchrig.recorder")
        if recorder is not None and recorder.get("dropped_total", "").isdigit():
            return int(recorder["dropped_total"])
        if schemas.RUN_EVENT in self.channels:
            events = self.table(schemas.RUN_EVENT)
            if "count" in events and "source" in events:
                mask = (events["source"] == "recorder").to_numpy(dtype=bool, na_value=False)
                counts = events.loc[mask, "count"]
                return int(counts.fillna(0).sum()) if mask.any() else None
        return None

    def _integrity(self) -> Integrity:
        scan = self._scan
        good = [chunk for chunk in scan.chunks if chunk.ok]
        last_end = max((chunk.end_ns for chunk in good), default=None)
        lost_span = None
        estimate = None
        if scan.cut_chunk_start_ns is not None and scan.cut_chunk_end_ns is not None:
            lost_span = (scan.cut_chunk_end_ns - scan.cut_chunk_start_ns) / 1e9
            messages = sum(chunk.messages for chunk in good)
            size = sum(chunk.uncompressed_bytes for chunk in good)
            if messages and size and scan.cut_chunk_uncompressed_bytes is not None:
                estimate = round(scan.cut_chunk_uncompressed_bytes / (size / messages))
        problems = list(scan.problems)
        return Integrity(
            finished=scan.finished,
            truncated=scan.truncated,
            file_bytes=scan.file_bytes,
            readable_bytes=scan.readable_bytes,
            unreadable_bytes=scan.unreadable_bytes,
            chunks=len(good),
            messages=scan.message_count,
            last_complete_chunk_end_ns=last_end,
            cut_chunk_start_ns=scan.cut_chunk_start_ns,
            cut_chunk_end_ns=scan.cut_chunk_end_ns,
            lost_span_s=lost_span,
            lost_messages_estimate=estimate,
            missing_messages=self._missing(),
            dropped_by_recorder=self._dropped(),
            damaged_chunks=sum(1 for chunk in scan.chunks if not chunk.ok),
            data_crc_checked=scan.data_crc_checked,
            summary_crc_checked=scan.summary_crc_checked,
            problems=problems,
        )


def _concat_tables(tables: list[pa.Table]) -> pa.Table:
    """The payload tables of one topic's channels, one after the other."""
    try:
        return pa.concat_tables(tables, promote_options="permissive")
    except (pa.ArrowInvalid, pa.ArrowTypeError) as err:
        raise PayloadError(f"its channels' columns do not agree ({err})") from err


class _Tables(Mapping[str, "pd.DataFrame"]):
    """``log.tables[topic]``: a mapping whose DataFrames are built on first access."""

    def __init__(self, log: BenchLog) -> None:
        self._log = log

    def __getitem__(self, topic: str) -> pd.DataFrame:
        return self._log.table(topic)

    def __iter__(self) -> Iterator[str]:
        return iter(self._log.topics)

    def __len__(self) -> int:
        return len(self._log.topics)


def open_log(
    path: str | os.PathLike[str], *, salvage: bool = False, cache_bytes: int | None = None
) -> BenchLog:
    """Open a benchrig MCAP log; ``LogError`` (exit 2) if it is not one or is damaged.

    A log cut short (no footer) opens with every complete chunk; ``log.integrity`` says what
    was lost. ``salvage=True`` also skips damaged chunks instead of refusing the file.
    ``cache_bytes`` bounds the decompressed chunks held (``scan_bytes``): a longer log's
    tables decompress their chunks again, a batch at a time.
    """
    target = Path(path)
    try:
        data = target.read_bytes()
    except FileNotFoundError as err:
        raise LogError(f"{target}: no such log file") from err
    except IsADirectoryError as err:
        raise LogError(f"{target}: is a directory, not a log file") from err
    except OSError as err:
        raise LogError(f"{target}: cannot read the log ({err.strerror or err})") from err
    try:
        scan = scan_bytes(data, salvage=salvage, cache_bytes=cache_bytes)
    except CorruptLog as err:
        hint = ""
        if data.startswith(MAGIC) and not salvage:
            hint = f"; `benchrig log recover {target} OUT` writes a copy of what is readable"
        raise LogError(f"{target}: not a readable MCAP log: {err}{hint}") from err
    return BenchLog(target, scan)

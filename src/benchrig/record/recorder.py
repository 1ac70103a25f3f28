"""The run recorder: one MCAP file per run, written as the run goes by a background thread.

Producers (the control loop, device threads) only put tuples on a bounded queue; one writer
thread encodes, writes and flushes a chunk on a timer (0.25 s, then fsync), so a killed process
loses about one flush interval. A full queue drops the newest message, counts it per topic, logs
a warning and records the count in a ``/run/event`` message and the closing metadata: never
silently. A write error (a full disk) stops the file there; ``close()`` raises it.

CAN frames, motor states and motor commands are written as CDR with their ros2msg schemas
(``encoding="json"``: as JSON, like every other topic); a message its CDR schema cannot hold
exactly goes to a JSON channel of the same topic (``docs/log-format.md``).
"""

from __future__ import annotations

import itertools
import json
import logging
import os
import threading
import time
import traceback as traceback_module
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Literal, Protocol, Self

import mcap

from benchrig import __version__
from benchrig.errors import CorruptLog
from benchrig.record import cdr, schemas
from benchrig.record.encode import encode_can, encode_json
from benchrig.record.mcap_writer import McapWriter

logger = logging.getLogger(__name__)

_time_ns = time.time_ns
_SEQ_MASK = 0xFFFFFFFF
_MAX_DEVICE_TIME_S = 1.8e10  # beyond this a device stamp would not fit in uint64 ns
_BATCH = 4096
_IDLE_WAIT_S = 0.005
_DROP_REPORT_INTERVAL_S = 1.0

# _AS_JSON: a message of a CDR topic that its schema cannot hold, on a JSON channel of the topic.
_CAN, _JSON, _CONTROL, _AS_JSON = 0, 1, 2, 3

Direction = Literal["tx", "rx"]
Outcome = Literal["completed", "aborted", "interrupted"]


class CanMessage(Protocol):
    """What ``write_can`` reads from a frame: the fields of ``can.Message`` (duck-typed, so
    ``benchrig.record`` does not import python-can)."""

    @property
    def arbitration_id(self) -> int: ...
    @property
    def is_extended_id(self) -> bool: ...
    @property
    def dlc(self) -> int: ...
    @property
    def data(self) -> bytes | bytearray: ...
    @property
    def is_error_frame(self) -> bool: ...
    @property
    def is_remote_frame(self) -> bool: ...
    @property
    def timestamp(self) -> float: ...


@dataclass(frozen=True)
class RecorderStats:
    """A snapshot of what the recorder wrote and what it could not."""

    written: dict[str, int]
    dropped: dict[str, int]
    late: int
    queue_size: int
    queue_high_water: int
    flushes: int
    bytes_written: int
    error: str | None
    closed: bool
    queued: int = 0  # messages waiting in the queue when the snapshot was taken

    @property
    def messages_written(self) -> int:
        """Messages written to the file, every topic."""
        return sum(self.written.values())

    @property
    def dropped_total(self) -> int:
        """Messages lost to a full queue or a write error, every topic."""
        return sum(self.dropped.values())


@dataclass
class _Counters:
    written: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)
    reported_dropped: int = 0
    late: int = 0
    high_water: int = 0
    flushes: int = 0
    bytes_written: int = 0


def _library() -> str:
    return f"benchrig {__version__}; benchrig.record.mcap_writer on mcap-python/{mcap.__version__}"


def _as_text(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return ""
    return str(value)


def _coerce_metadata(metadata: Mapping[str, Mapping[str, object]]) -> dict[str, dict[str, str]]:
    """MCAP metadata holds strings only: booleans become true/false, None an empty string."""
    return {
        str(name): {str(key): _as_text(value) for key, value in record.items()}
        for name, record in metadata.items()
    }


_COMPRESSION = {"zstd": "zstd", "lz4": "lz4", "none": ""}


class Recorder:
    """Writes one run to one MCAP file; ``write`` and ``write_can`` never wait on the disk.

    Call ``start(metadata, attachments)`` once the run is known, ``write``/``write_can`` from any
    thread, and ``close(outcome, reason)`` on every exit path (or use it as a context manager).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        flush_interval_s: float = 0.25,
        queue_size: int = 200_000,
        fsync: bool = True,
        chunk_size: int = 1024 * 1024,
        compression: Literal["zstd", "lz4", "none"] = "zstd",
        overwrite: bool = False,
        extra_schemas: Mapping[str, Mapping[str, Any]] | None = None,
        close_timeout_s: float = 30.0,
        encoding: Literal["cdr", "json"] = "cdr",
    ) -> None:
        if flush_interval_s <= 0:
            raise ValueError(f"flush_interval_s must be > 0 s, got {flush_interval_s} s")
        if queue_size < 1:
            raise ValueError(f"queue_size must be at least 1 message, got {queue_size}")
        if encoding not in ("cdr", "json"):
            raise ValueError(f"encoding must be 'cdr' or 'json', got {encoding!r}")
        #: How the high-rate topics are written (CAN frames, motor states and commands): CDR
        #: with ros2msg schemas, or JSON as every other topic is.
        self.encoding = encoding
        self._encode_can = cdr.encode_can_cdr if encoding == "cdr" else encode_can
        self._encoders: dict[str, Any] = {}
        self.path = Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.queue_size = int(queue_size)
        self._fsync = fsync
        self._close_timeout_s = close_timeout_s
        self._extra = {topic: dict(schema) for topic, schema in (extra_schemas or {}).items()}
        self._known_topics: set[str] = set()
        self._queue: deque[tuple[Any, ...]] = deque()
        self._wake = threading.Event()
        self._drop_lock = threading.Lock()
        self._close_lock = threading.Lock()
        self._sequences: dict[str, itertools.count[int]] = {}
        self._can_sequences = (itertools.count(), itertools.count())
        self._counters = _Counters()
        self._can_written = [0, 0]
        self._flushed: dict[str, int] = {}  # written counts at the last good flush
        self._channels: dict[str, int] = {}
        self._json_channels: dict[str, int] = {}
        self._can_channels: list[int] = [0, 0]
        self._schema_ids: dict[str, int] = {}
        self._drop_pending = False
        self._last_drop_report = 0.0
        self._error: BaseException | None = None
        self._started = False
        self._closed = False
        self._run_info: dict[str, Any] = {"protocol": "", "rig": "", "simulated": False}

        self._file: IO[bytes] = open(self.path, "wb" if overwrite else "xb")  # noqa: SIM115
        try:
            self._writer = McapWriter(
                self._file, chunk_size=chunk_size, compression=_COMPRESSION[compression]
            )
            self._writer.start(profile="", library=_library())
            self._writer.add_metadata(
                "benchrig.log",
                {
                    "format_version": schemas.SCHEMA_VERSION,
                    "flush_interval_s": repr(self.flush_interval_s),
                    "queue_size": str(self.queue_size),
                    "created_ns": str(_time_ns()),
                },
            )
            self._file.flush()
        except BaseException:
            self._file.close()
            raise
        self._thread = threading.Thread(target=self._run, name="benchrig-recorder", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ producer side

    def start(
        self,
        metadata: Mapping[str, Mapping[str, object]],
        attachments: Iterable[tuple[str, str, bytes]] = (),
        *,
        protocol: str | None = None,
        rig: str | None = None,
        simulated: bool | None = None,
    ) -> None:
        """Write the metadata records and attachments, then the ``started`` lifecycle message.

        ``protocol``, ``rig`` and ``simulated`` default to the ``benchrig`` metadata record's
        ``protocol_path``, ``rig_name`` and ``simulated`` entries.
        """
        if self._started:
            raise RuntimeError("Recorder.start() was already called")
        if self._closed:
            raise RuntimeError("Recorder.start() after close()")
        records = _coerce_metadata(metadata)
        files = [
            (str(name), str(media_type), bytes(data)) for name, media_type, data in attachments
        ]
        info = records.get("benchrig", {})
        self._run_info = {
            "protocol": protocol if protocol is not None else info.get("protocol_path", ""),
            "rig": rig if rig is not None else info.get("rig_name", ""),
            "simulated": simulated if simulated is not None else info.get("simulated") == "true",
        }
        self._started = True
        now = _time_ns()

        def write_header_records() -> bool:
            for name, record in records.items():
                self._writer.add_metadata(name, record)
            for name, media_type, data in files:
                self._writer.add_attachment(now, now, name, media_type, data)
            self._file.flush()
            return False

        self._queue.append((_CONTROL, write_header_records))
        self._put_json(schemas.RUN_LIFECYCLE, {"event": "started", **self._run_info}, now, now)

    def add_metadata(self, name: str, record: Mapping[str, object]) -> None:
        """Queue one more metadata record (values become strings), written in order with the
        messages; for facts known only at the end of a run. Ignored after ``close()``."""
        if self._closed:
            return
        values = _coerce_metadata({name: record})[name]

        def write_record() -> bool:
            self._writer.add_metadata(name, values)
            return False

        self._queue.append((_CONTROL, write_record))

    def write(
        self,
        topic: str,
        message: Mapping[str, Any],
        log_time_ns: int | None = None,
        publish_time_ns: int | None = None,
    ) -> None:
        """Queue one message; it is encoded here (so the dict may be reused), written later.

        ``log_time_ns`` defaults to ``time.time_ns()`` now; ``publish_time_ns`` (the device's
        own time, where it has one) defaults to the log time.
        """
        log_time = _time_ns() if log_time_ns is None else log_time_ns
        if topic not in self._known_topics:
            self._check_topic(topic)
        if self._closed:
            self._late(topic)
            return
        if len(self._queue) >= self.queue_size:
            self._drop(topic)
            return
        encode = self._encoders.get(topic) or self._encoder(topic)
        kind = _JSON
        payload = encode(message)  # first: a message that cannot be encoded spends nothing
        if payload is None:
            kind, payload = _AS_JSON, encode_json(message)
        sequences = self._sequences.get(topic)
        if sequences is None:
            sequences = self._sequences.setdefault(topic, itertools.count())
        self._queue.append(
            (
                kind,
                topic,
                log_time,
                log_time if publish_time_ns is None else publish_time_ns,
                next(sequences) & _SEQ_MASK,
                payload,
            )
        )

    def write_can(
        self,
        msg: CanMessage,
        direction: Direction,
        bus: str,
        log_time_ns: int | None = None,
    ) -> None:
        """Queue one raw CAN frame on ``/can/tx`` or ``/can/rx``: the control loop's fast path."""
        log_time = _time_ns() if log_time_ns is None else log_time_ns
        if direction == "rx":
            rx = 1
        elif direction == "tx":
            rx = 0
        else:
            raise ValueError(f"direction must be 'tx' or 'rx', got {direction!r}")
        if self._closed:
            self._late(schemas.CAN_RX if rx else schemas.CAN_TX)
            return
        if len(self._queue) >= self.queue_size:
            self._drop(schemas.CAN_RX if rx else schemas.CAN_TX)
            return
        self._queue.append(
            (
                _CAN,
                rx,
                log_time,
                next(self._can_sequences[rx]) & _SEQ_MASK,
                msg.arbitration_id,
                msg.is_extended_id,
                msg.dlc,
                bytes(msg.data),
                bus,
                msg.is_error_frame,
                msg.is_remote_frame,
                msg.timestamp,
            )
        )

    def close(
        self,
        outcome: Outcome | str = "completed",
        reason: str = "",
        traceback: str | None = None,
        exit_code: int | None = None,
    ) -> None:
        """Write the ``ended`` lifecycle message and the summary, finish the file, join the thread.

        Safe to call twice (the second call does nothing). Raises the writer thread's error, if
        it had one (for example a full disk), once the thread is joined and the file closed.
        """
        with self._close_lock:
            if self._closed:
                return
            now = _time_ns()
            ended = {
                "event": "ended",
                **self._run_info,
                "outcome": outcome,
                "reason": reason,
                "traceback": traceback,
                "exit_code": exit_code,
            }
            self._put_json(schemas.RUN_LIFECYCLE, ended, now, now)
            self._closed = True
            self._queue.append((_CONTROL, self._finish))
            self._wake.set()
        self._thread.join(self._close_timeout_s)
        if self._thread.is_alive():
            raise TimeoutError(
                f"the recorder thread did not finish {self.path} within "
                f"{self._close_timeout_s} s; the file is left as a cut log (recoverable)"
            )
        if self._error is not None:
            raise self._error

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None:
            self.close("completed", "")
            return
        outcome = "interrupted" if isinstance(exc, KeyboardInterrupt) else "aborted"
        text = "".join(traceback_module.format_exception(exc_type, exc, tb))
        self.close(outcome, f"{type(exc).__name__}: {exc}", text, None)

    @property
    def error(self) -> BaseException | None:
        """The writer thread's error (for example a full disk), or None while all is well.

        After an error nothing more reaches the file (every message is counted as dropped):
        the runner should check this between steps and stop a run whose evidence is lost.
        """
        return self._error

    @property
    def stats(self) -> RecorderStats:
        """Counts per topic written and dropped, queue high-water mark, bytes on disk."""
        counters = self._counters
        written = self._written_counts()
        with self._drop_lock:
            dropped = dict(counters.dropped)
        return RecorderStats(
            written=written,
            dropped=dropped,
            late=counters.late,
            queue_size=self.queue_size,
            queue_high_water=counters.high_water,
            flushes=counters.flushes,
            bytes_written=counters.bytes_written,
            error=None if self._error is None else f"{type(self._error).__name__}: {self._error}",
            closed=self._closed and not self._thread.is_alive(),
            queued=len(self._queue),
        )

    def _written_counts(self) -> dict[str, int]:
        written = dict(self._counters.written)
        for rx, topic in ((0, schemas.CAN_TX), (1, schemas.CAN_RX)):
            if self._can_written[rx]:
                written[topic] = self._can_written[rx]
        return written

    # ------------------------------------------------------------------ producer helpers

    def _encoder(self, topic: str) -> Any:
        """The payload encoder of a topic: its CDR schema's, or JSON."""
        found = None if topic in self._extra else schemas.cdr_schema_for(topic)
        if self.encoding == "cdr" and found is not None:
            encode = cdr.encoder(cdr.parse_layout(found.name, found.text))
        else:
            encode = encode_json
        return self._encoders.setdefault(topic, encode)

    def _check_topic(self, topic: str) -> None:
        if topic in self._extra or schemas.schema_for(topic) is not None:
            self._known_topics.add(topic)
            return
        raise ValueError(
            f"unknown log topic {topic!r}: known topics are {', '.join(schemas.topics())} "
            "(pass extra_schemas= to Recorder for others)"
        )

    def _put_json(self, topic: str, message: Mapping[str, Any], log_time: int, pub: int) -> None:
        """Queue a message of the recorder's own, past the queue bound (never dropped)."""
        sequences = self._sequences.setdefault(topic, itertools.count())
        payload = encode_json(message)
        self._queue.append((_JSON, topic, log_time, pub, next(sequences) & _SEQ_MASK, payload))

    def _drop(self, topic: str) -> None:
        """Count a message the full queue cannot take; its sequence number is spent, so the
        reader sees the gap exactly where the message would have been."""
        if topic == schemas.CAN_RX:
            next(self._can_sequences[1])
        elif topic == schemas.CAN_TX:
            next(self._can_sequences[0])
        else:
            next(self._sequences.setdefault(topic, itertools.count()))
        with self._drop_lock:
            dropped = self._counters.dropped
            dropped[topic] = dropped.get(topic, 0) + 1
            self._drop_pending = True

    def _late(self, topic: str) -> None:
        with self._drop_lock:
            self._counters.late += 1
            first = self._counters.late == 1
        if first:
            logger.warning(
                "message on %s after the recorder of %s was closed: not recorded "
                "(counted in stats.late)",
                topic,
                self.path,
            )

    # ------------------------------------------------------------------ writer thread

    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as err:
            self._error = err
            logger.exception("recorder of %s failed; the log stops here (recoverable)", self.path)
            self._close_after_error()
            self._count_unwritten_as_dropped()
            self._discard()

    def _loop(self) -> None:
        next_flush = time.monotonic() + self.flush_interval_s
        while True:
            if self._process_batch():
                return
            now = time.monotonic()
            if self._drop_pending and now - self._last_drop_report >= _DROP_REPORT_INTERVAL_S:
                self._report_drops(now)
            if now >= next_flush:
                self._flush()
                next_flush = now + self.flush_interval_s
            if not self._queue:
                self._wake.wait(max(0.0, min(_IDLE_WAIT_S, next_flush - now)))
                self._wake.clear()

    def _process_batch(self) -> bool:
        """Write up to one batch from the queue; True once the close marker was processed."""
        queue = self._queue
        self._counters.high_water = max(self._counters.high_water, len(queue))
        pop = queue.popleft
        add = self._writer.add_message
        encode_can = self._encode_can
        can_channels = self._can_channels
        can_written = self._can_written
        written = self._counters.written
        for _ in range(_BATCH):
            try:
                item = pop()
            except IndexError:
                return False
            kind = item[0]
            if kind == _CAN:
                (_, rx, log_time, seq, arb, ext, dlc, data, bus, err, rtr, stamp) = item
                channel = can_channels[rx] or self._can_channel(rx)
                payload = encode_can(bus, arb, ext, dlc, data, err, rtr, stamp)
                publish = int(stamp * 1e9) if 0.0 < stamp < _MAX_DEVICE_TIME_S else log_time
                add(channel, log_time, payload, publish, seq)
                can_written[rx] += 1
            elif kind == _JSON:
                (_, topic, log_time, publish, seq, payload) = item
                channel = self._channels.get(topic) or self._channel(topic)
                add(channel, log_time, payload, publish, seq)
                written[topic] = written.get(topic, 0) + 1
            elif kind == _AS_JSON:
                (_, topic, log_time, publish, seq, payload) = item
                channel = self._json_channels.get(topic) or self._json_channel(topic)
                add(channel, log_time, payload, publish, seq)
                written[topic] = written.get(topic, 0) + 1
            elif item[1]():
                return True
        return False

    def _can_channel(self, rx: int) -> int:
        channel = self._channel(schemas.CAN_RX if rx else schemas.CAN_TX)
        self._can_channels[rx] = channel
        return channel

    def _channel(self, topic: str) -> int:
        """Register the topic's schema (once per schema) and channel on first use."""
        binary = None if topic in self._extra else schemas.cdr_schema_for(topic)
        if self.encoding == "cdr" and binary is not None:
            channel = self._register(topic, binary.name, cdr.SCHEMA_ENCODING, binary.data, "cdr")
        else:
            channel = self._json_channel(topic)
        self._channels[topic] = channel
        return channel

    def _json_channel(self, topic: str) -> int:
        """The topic's JSON channel (a CDR topic has one too once a message needs it)."""
        if topic in self._extra:
            schema = schemas.TopicSchema(
                str(self._extra[topic].get("title", topic)), self._extra[topic]
            )
        else:
            found = schemas.schema_for(topic)
            schema = (
                found
                if found is not None
                else schemas.TopicSchema("benchrig.Untyped", schemas.UNTYPED)
            )
        channel = self._register(
            topic, schema.name, schemas.SCHEMA_ENCODING, schema.data, schemas.MESSAGE_ENCODING
        )
        self._json_channels[topic] = channel
        return channel

    def _register(
        self, topic: str, name: str, schema_encoding: str, data: bytes, message_encoding: str
    ) -> int:
        schema_id = self._schema_ids.get(name)
        if schema_id is None:
            schema_id = self._writer.register_schema(name, schema_encoding, data)
            self._schema_ids[name] = schema_id
        return self._writer.register_channel(
            topic,
            message_encoding,
            schema_id,
            {"benchrig.schema_version": schemas.SCHEMA_VERSION},
        )

    def _flush(self) -> None:
        self._writer.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._counters.flushes += 1
        self._counters.bytes_written = self._file.tell()
        self._flushed = self._written_counts()

    def _report_drops(self, now: float) -> None:
        """Say loudly that messages were dropped: a warning and a ``/run/event`` message."""
        with self._drop_lock:
            dropped = dict(self._counters.dropped)
            self._drop_pending = False
        self._last_drop_report = now
        total = sum(dropped.values())
        new = total - self._counters.reported_dropped
        if new <= 0:
            return
        self._counters.reported_dropped = total
        by_topic = ", ".join(f"{topic}: {count}" for topic, count in sorted(dropped.items()))
        text = (
            f"recorder queue full ({self.queue_size} messages): {new} messages dropped, "
            f"{total} in total so far ({by_topic})"
        )
        logger.warning("%s: %s", self.path, text)
        stamp = _time_ns()
        event = {"level": "warning", "source": "recorder", "message": text, "count": new}
        sequences = self._sequences.setdefault(schemas.RUN_EVENT, itertools.count())
        channel = self._channels.get(schemas.RUN_EVENT) or self._channel(schemas.RUN_EVENT)
        self._writer.add_message(
            channel, stamp, encode_json(event), stamp, next(sequences) & _SEQ_MASK
        )
        self._counters.written[schemas.RUN_EVENT] = (
            self._counters.written.get(schemas.RUN_EVENT, 0) + 1
        )

    def _finish(self) -> bool:
        """The close marker: write what is left, the summary metadata, the MCAP summary."""
        while not self._process_batch():
            if not self._queue:
                break
        self._report_drops(time.monotonic())
        stats = self.stats
        self._writer.add_metadata(
            "benchrig.recorder",
            {
                "messages_written": str(stats.messages_written),
                "dropped_total": str(stats.dropped_total),
                "dropped_by_topic": json.dumps(stats.dropped, sort_keys=True),
                "written_by_topic": json.dumps(stats.written, sort_keys=True),
                "queue_size": str(stats.queue_size),
                "queue_high_water": str(stats.queue_high_water),
                "flushes": str(stats.flushes),
                "closed_ns": str(_time_ns()),
            },
        )
        self._writer.finish()
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._counters.bytes_written = self._file.tell()
        self._file.close()
        self._count_late()
        return True

    def _count_late(self) -> None:
        """Messages queued after the close marker (a producer racing close()) are counted."""
        late = 0
        while self._queue:
            if self._queue.popleft()[0] != _CONTROL:
                late += 1
        if late:
            with self._drop_lock:
                self._counters.late += late
            logger.warning("%d messages arrived after %s was closed: not recorded", late, self.path)

    def _close_after_error(self) -> None:
        try:
            self._file.close()
        except OSError:
            logger.exception("closing %s after a write error failed", self.path)

    def _count_unwritten_as_dropped(self) -> None:
        """After a write error, count as written what the file holds (read back from it), and
        the rest as dropped; if it cannot be read back, what the last good flush had written."""
        on_disk = _messages_in(self.path)
        kept = on_disk if on_disk is not None else self._flushed
        with self._drop_lock:
            for topic, count in self._written_counts().items():
                lost = count - min(count, kept.get(topic, 0))
                if lost > 0:
                    self._counters.dropped[topic] = self._counters.dropped.get(topic, 0) + lost
            written = {t: min(n, kept.get(t, 0)) for t, n in self._written_counts().items()}
            self._counters.written = {
                t: n for t, n in written.items() if t not in (schemas.CAN_TX, schemas.CAN_RX)
            }
            self._can_written = [written.get(schemas.CAN_TX, 0), written.get(schemas.CAN_RX, 0)]

    def _discard(self) -> None:
        """After a write error: count everything still coming as dropped until close()."""
        while True:
            try:
                item = self._queue.popleft()
            except IndexError:
                if self._closed and not self._queue:
                    return
                self._wake.wait(_IDLE_WAIT_S)
                self._wake.clear()
                continue
            if item[0] == _CONTROL:
                if item[1] == self._finish:
                    self._count_late()
                    return
                continue
            topic = item[1] if item[0] != _CAN else (schemas.CAN_RX if item[1] else schemas.CAN_TX)
            self._drop(topic)


def _messages_in(path: Path) -> dict[str, int] | None:
    """Messages per topic that a (cut) log holds, or None if it cannot be read back."""
    from benchrig.record.scan import scan_bytes  # only after a write error

    try:
        scan = scan_bytes(path.read_bytes())
    except (OSError, CorruptLog):
        return None
    counts: dict[str, int] = {}
    for channel_id, blocks in scan.blocks.items():
        topic = scan.channels[channel_id].topic
        counts[topic] = counts.get(topic, 0) + sum(len(block.start) for block in blocks)
    return counts

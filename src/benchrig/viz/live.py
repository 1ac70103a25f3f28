"""The live sink: a run's messages to Rerun as they happen, without slowing the control loop.

``RerunSink.write(topic, message, log_time_ns)`` (the runner's extra-sink interface) only copies
the message onto a queue. One thread, ``benchrig-viz-live``, wakes every ``flush_interval_s``,
sorts what arrived by log time, holds back the last ``reorder_window_s`` (threads write a
message a little after stamping it, so a later stamp may arrive first), and feeds the rest to
the same ``Translator`` that rebuilds views from a log: a live recording and a rebuilt one
match. ``close()`` translates what is left, finishes every output and joins the thread.
"""

from __future__ import annotations

import bisect
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Self

from benchrig.plan import Plan
from benchrig.viz.blueprint import run_blueprint
from benchrig.viz.columns import Columns, RowColumns, flatten
from benchrig.viz.context import RunContext
from benchrig.viz.stream import APPLICATION_ID, ViewerError, ViewerTarget, open_recording
from benchrig.viz.translate import Translator, ViewOptions

log = logging.getLogger(__name__)

THREAD_NAME = "benchrig-viz-live"

_Item = tuple[str, int, dict[str, Any]]


@dataclass(frozen=True)
class LiveStats:
    """What the live sink did: messages queued, translated, dropped, late; batches; errors."""

    queued: int
    translated: int
    dropped: int
    late: int
    batches: int
    rows_sent: int
    error: str | None
    closed: bool


class RerunSink:
    """A live sink for ``RunOptions.extra_sinks``: every non-CAN message to Rerun, batched.

    The recording is opened here, so a viewer that cannot start fails before the run does
    (``ViewerError``). ``plan`` (a ``Plan`` or its ``to_json_dict()``) gives the foot targets,
    the scale's sign and the calibration; give the same ``options`` as a rebuild to compare.
    ``clock`` (ns since the epoch, the runner's clock) only matters to tests.
    """

    def __init__(
        self,
        target: ViewerTarget,
        *,
        plan: Plan | Mapping[str, Any] | None = None,
        options: ViewOptions | None = None,
        flush_interval_s: float = 0.1,
        reorder_window_s: float = 0.25,
        max_queued: int = 2_000_000,
        application_id: str = APPLICATION_ID,
        name: str | None = None,
        clock: Callable[[], int] = time.time_ns,
    ) -> None:
        if not flush_interval_s > 0:
            raise ValueError(f"flush_interval_s must be > 0 s, got {flush_interval_s!r}")
        if reorder_window_s < 0:
            raise ValueError(f"reorder_window_s must be >= 0 s, got {reorder_window_s!r}")
        if max_queued < 1:
            raise ValueError(f"max_queued must be at least 1 message, got {max_queued!r}")
        self.target = target
        self.flush_interval_s = float(flush_interval_s)
        self.reorder_window_ns = round(reorder_window_s * 1e9)
        self.max_queued = int(max_queued)
        self._clock = clock
        context = RunContext.from_plan(plan)
        self._translator = Translator(context, options)
        self._recording = open_recording(
            target,
            run_blueprint(context.motors),
            application_id=application_id,
            name=name or f"{context.protocol or 'run'} (live)",
        )
        try:
            self._translator.log_static(self._recording.rec)
        except BaseException:
            self._recording.discard()
            raise
        self._queue: deque[_Item] = deque()
        self._pending: list[_Item] = []
        self._stop = threading.Event()
        self._close_lock = threading.Lock()
        self._count_lock = threading.Lock()
        self._closed = False
        self._error: BaseException | None = None
        self._queued = 0
        self._translated = 0
        self._dropped = 0
        self._late = 0
        self._batches = 0
        self._last_fed_ns: int | None = None
        self._thread = threading.Thread(target=self._run, name=THREAD_NAME, daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ producer side

    def write(self, topic: str, message: Mapping[str, Any], log_time_ns: int | None = None) -> None:
        """Queue one message (copied now: the caller may reuse the dict). Never blocks."""
        if self._closed or self._error is not None or topic.startswith("/can/"):
            return
        if len(self._queue) >= self.max_queued:
            self._drop(topic)
            return
        stamp = self._clock() if log_time_ns is None else int(log_time_ns)
        copied = dict(message)
        if not topic.startswith("/motor/"):  # low-rate topics may nest (``lengths_m``)
            copied = flatten(copied)
        self._queue.append((topic, stamp, copied))
        self._queued += 1

    def _drop(self, topic: str) -> None:
        with self._count_lock:
            self._dropped += 1
            first = self._dropped == 1
        if first:
            log.warning(
                "live Rerun view falls behind: dropping messages (first on %s); the log is "
                "complete, rebuild the views from it with `benchrig replay LOG --rerun`",
                topic,
            )

    # ------------------------------------------------------------------ worker thread

    def _run(self) -> None:
        try:
            while True:
                stopping = self._stop.wait(self.flush_interval_s)
                self._translate(final=stopping)
                if stopping:
                    return
        except Exception as err:
            self._error = err
            log.exception("live Rerun view stopped; the run and its log go on")

    def _translate(self, *, final: bool) -> None:
        ready = self._ready(final)
        if not ready:
            return
        if self._last_fed_ns is not None and ready[0][1] < self._last_fed_ns:
            late = bisect.bisect_left(ready, self._last_fed_ns, key=_log_time)
            self._late += late
            log.debug("%d messages arrived after the reorder window", late)
        self._last_fed_ns = ready[-1][1]
        self._translator.feed(self._recording.rec, _batch(ready))
        self._translated += len(ready)
        self._batches += 1

    def _ready(self, final: bool) -> list[_Item]:
        """The queued messages in log-time order that are older than the reorder window (all
        of them when ``final``); the younger wait in ``_pending``."""
        queue, pending = self._queue, self._pending
        while queue:
            pending.append(queue.popleft())
        if not pending:
            return []
        pending.sort(key=_log_time)
        if final:
            ready, self._pending = pending, []
        else:
            cut = bisect.bisect_right(
                pending, self._clock() - self.reorder_window_ns, key=_log_time
            )
            ready, self._pending = pending[:cut], pending[cut:]
        return ready

    # ------------------------------------------------------------------ closing

    def close(self, timeout_s: float = 30.0) -> None:
        """Translate what is queued, finish every output, join the thread. Safe to call twice.

        Raises ``ViewerError`` if the live view failed during the run (the run itself and its
        log are unaffected) or the thread did not finish within ``timeout_s``.
        """
        with self._close_lock:
            if self._closed:
                return
            self._closed = True
        self._stop.set()
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            self._recording.discard()
            raise ViewerError(
                f"the live Rerun view did not finish within {timeout_s:g} s; "
                "rebuild it from the log with `benchrig replay LOG --rerun`"
            )
        self._recording.close(timeout_s)
        if self._error is not None:
            raise ViewerError(f"the live Rerun view failed: {self._error}") from self._error

    @property
    def stats(self) -> LiveStats:
        """A snapshot of the counters."""
        return LiveStats(
            queued=self._queued,
            translated=self._translated,
            dropped=self._dropped,
            late=self._late,
            batches=self._batches,
            rows_sent=self._translator.rows_sent,
            error=None if self._error is None else f"{type(self._error).__name__}: {self._error}",
            closed=self._closed,
        )

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _batch(items: list[_Item]) -> dict[str, Columns]:
    """Messages as columns per topic (each topic's rows in the items' order)."""
    grouped: dict[str, tuple[list[int], list[dict[str, Any]]]] = {}
    for topic, stamp, message in items:
        times, rows = grouped.setdefault(topic, ([], []))
        times.append(stamp)
        rows.append(message)
    return {topic: RowColumns(times, rows) for topic, (times, rows) in grouped.items()}


def _log_time(item: _Item) -> int:
    return item[1]

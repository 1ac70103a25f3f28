"""Rebuild a run's Rerun views from its MCAP log alone, on the log's own timeline.

The log's tables go through the same ``Translator`` as a live run, in windows of log time (the
translator carries its state across windows exactly as across live batches), so a recording
rebuilt here and one made live during the run hold the same entities and values.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from benchrig.record import BenchLog, open_log, schemas
from benchrig.viz.blueprint import run_blueprint
from benchrig.viz.columns import Columns, FrameColumns
from benchrig.viz.context import RunContext
from benchrig.viz.stream import APPLICATION_ID, ViewerError, ViewerTarget, open_recording
from benchrig.viz.translate import Translator, ViewOptions

log = logging.getLogger(__name__)

#: Topics the views never draw (raw frames: their decoded meaning is on the motor topics).
SKIPPED_TOPICS = frozenset({schemas.CAN_TX, schemas.CAN_RX})
#: Log time per translated window: bounds memory on long runs, changes nothing in the output.
WINDOW_S = 60.0


@dataclass(frozen=True)
class RebuildResult:
    """What was rebuilt, from what, and how long it took."""

    log_path: Path
    target: ViewerTarget
    messages: int
    windows: int
    rows_sent: int
    seconds: float


def _drawable_tables(bench_log: BenchLog) -> dict[str, pd.DataFrame]:
    """The table of every topic the views draw that has messages."""
    return {
        topic: bench_log.table(topic)
        for topic, info in bench_log.channels.items()
        if topic not in SKIPPED_TOPICS and info.message_count
    }


def _window(
    tables: dict[str, pd.DataFrame], times: dict[str, np.ndarray], low: int, high: int
) -> dict[str, Columns]:
    """The rows of every table with a log time in [low, high)."""
    batch: dict[str, Columns] = {}
    for topic, frame in tables.items():
        first, last = np.searchsorted(times[topic], [low, high], side="left")
        if last > first:
            batch[topic] = FrameColumns(frame.iloc[int(first) : int(last)])
    return batch


def log_batches(bench_log: BenchLog, window_s: float = WINDOW_S) -> Iterator[dict[str, Columns]]:
    """The log's drawable topics as batches of columns, one per window of log time."""
    if not window_s > 0:
        raise ValueError(f"window_s must be > 0 s, got {window_s!r}")
    tables = _drawable_tables(bench_log)
    if not tables:
        return
    times = {
        topic: frame["log_time_ns"].to_numpy(dtype=np.int64) for topic, frame in tables.items()
    }
    start = min(int(t[0]) for t in times.values())
    end = max(int(t[-1]) for t in times.values())
    step = max(1, round(window_s * 1e9))
    for low in range(start, end + 1, step):
        batch = _window(tables, times, low, low + step)
        if batch:
            yield batch


def rebuild_from_log(
    log_path: str | os.PathLike[str] | BenchLog,
    *,
    save: Path | None = None,
    spawn: bool = False,
    connect: str | None = None,
    target: ViewerTarget | None = None,
    options: ViewOptions | None = None,
    salvage: bool = False,
    window_s: float = WINDOW_S,
    application_id: str = APPLICATION_ID,
) -> RebuildResult:
    """Rebuild the run views of one log and send them to a file, a new viewer and/or a URL.

    ``save``, ``spawn`` and ``connect`` build the ``ViewerTarget`` (or pass ``target`` for the
    other outputs); at least one is needed. A log cut short is drawn up to its last complete
    chunk (``salvage`` also skips damaged chunks). ``window_s`` of log time is translated at a
    time (memory only: the output does not depend on it). Raises ``LogError`` for an unreadable
    log and ``ViewerError`` when the output cannot be set up.
    """
    started = time.perf_counter()
    if target is None:
        target = ViewerTarget(
            save=Path(save) if save is not None else None, spawn=spawn, connect=connect
        )
    if target.empty:
        raise ViewerError("rebuild_from_log: nothing to send to (save=, spawn= or connect=)")
    bench_log = log_path if isinstance(log_path, BenchLog) else open_log(log_path, salvage=salvage)
    context = RunContext.from_log(bench_log)
    translator = Translator(context, options)
    name = f"{context.protocol or bench_log.path.stem} (from {bench_log.path.name})"
    windows = 0
    with open_recording(
        target, run_blueprint(context.motors), application_id=application_id, name=name
    ) as recording:
        translator.log_static(recording.rec)
        for batch in log_batches(bench_log, window_s):
            translator.feed(recording.rec, batch)
            windows += 1
    seconds = time.perf_counter() - started
    log.info(
        "rebuilt the views of %s (%d rows) in %.2f s -> %s",
        bench_log.path,
        translator.rows_sent,
        seconds,
        target.describe(),
    )
    return RebuildResult(
        bench_log.path, target, bench_log.message_count, windows, translator.rows_sent, seconds
    )

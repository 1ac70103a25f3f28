"""Thin senders on a ``RecordingStream``: every temporal row goes through ``send_columns``.

``log()`` would stamp rows with the SDK's own wall-clock ``log_time`` and ``log_tick``; a
recording rebuilt from a log years later must carry the log's times only, so temporal data is
always sent as columns on ``TIMELINE`` (ns as ``datetime64[ns]``: a bare number would be taken as
seconds). ``log()`` is used for static styling alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr
from numpy.typing import ArrayLike, NDArray

from benchrig.viz.paths import TIMELINE


def time_column(times_ns: ArrayLike) -> rr.TimeColumn:
    """Log times (ns since the epoch) as the recording's timestamp timeline."""
    stamps = np.asarray(times_ns, dtype=np.int64).view("datetime64[ns]")
    return rr.TimeColumn(TIMELINE, timestamp=stamps)


def send_scalars(
    rec: rr.RecordingStream,
    entity: str,
    times_ns: NDArray[np.int64],
    values: ArrayLike,
    previous_kept: bool = False,
) -> tuple[int, bool]:
    """One scalar series. A NaN value is not drawn; the first NaN after a value sends an empty
    row instead, which breaks the plotted line there (a commanded current that stops, then
    starts again later, is not joined by a straight line). ``previous_kept`` says whether the
    row before this batch had a value. Returns the rows sent and whether the last had a value.
    """
    data = np.asarray(values, dtype=np.float64)
    if not len(data):
        return 0, previous_kept
    keep = np.isfinite(data)
    before = np.empty_like(keep)
    before[0] = previous_kept
    before[1:] = keep[:-1]
    rows = keep | (before & ~keep)
    if rows.any():
        rec.send_columns(
            entity,
            indexes=[time_column(times_ns[rows])],
            columns=rr.Scalars.columns(scalars=data[keep]).partition(keep[rows].astype(np.int64)),
        )
    return int(rows.sum()), bool(keep[-1])


def send_states(
    rec: rr.RecordingStream, entity: str, times_ns: Sequence[int], states: Sequence[str]
) -> int:
    """State-timeline changes (an empty string ends the state). Returns the rows sent."""
    if not states:
        return 0
    rec.send_columns(
        entity,
        indexes=[time_column(times_ns)],
        columns=rr.StateChange.columns(state=list(states)),
    )
    return len(states)


def send_texts(
    rec: rr.RecordingStream,
    entity: str,
    times_ns: Sequence[int],
    texts: Sequence[str],
    levels: Sequence[str],
) -> int:
    """Text-log lines with their levels (``INFO``, ``WARN``, ...). Returns the rows sent."""
    if not texts:
        return 0
    rec.send_columns(
        entity,
        indexes=[time_column(times_ns)],
        columns=rr.TextLog.columns(text=list(texts), level=list(levels)),
    )
    return len(texts)


def send_row(
    rec: rr.RecordingStream, entity: str, time_ns: int, *archetypes: rr.AsComponents
) -> None:
    """One row of whole archetypes (an image, a transform) at one log time."""
    columns = [
        batch.partition([len(batch.as_arrow_array())])
        for archetype in archetypes
        for batch in archetype.as_component_batches()
    ]
    rec.send_columns(entity, indexes=[time_column([time_ns])], columns=columns)

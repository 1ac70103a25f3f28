"""Gather: what one log holds for the analysis, found by time and by plan step.

The tables the analysis reads, the scale samples and live predictions inside a step's window,
time series for plots, which steps belong to which repeat, and when a group of steps ran.
Nothing here summarises or judges (``benchrig.report.analysis`` does).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from benchrig.plan import MOTORS, PlanStep, SampleScaleStep
from benchrig.record import schemas
from benchrig.report.source import RunSource, StepEvents

#: Longest series drawn per motor and repeat (decimated by a fixed stride beyond).
TRACE_POINTS_MAX = 500

_EMPTY_STATES = pd.DataFrame(
    {
        "log_time_ns": np.empty(0, dtype=np.int64),
        "position_rad": np.empty(0),
        "current_a": np.empty(0),
    }
)


@dataclass(frozen=True)
class Tables:
    """The topics the analysis reads (motor states always present, maybe empty)."""

    motors: dict[str, pd.DataFrame]
    commands: dict[str, pd.DataFrame | None]
    scale: pd.DataFrame | None
    live: pd.DataFrame | None

    @property
    def has_motors(self) -> bool:
        """Every motor reported at least one state."""
        return all(len(frame) for frame in self.motors.values())


def read_tables(source: RunSource) -> Tables:
    """The motor states and commands, the scale samples and the live predictions of a log."""
    motors = {}
    for motor in MOTORS:
        frame = source.table(schemas.motor_state_topic(motor))
        motors[motor] = frame if frame is not None else _EMPTY_STATES
    commands = {m: source.table(schemas.motor_command_topic(m)) for m in MOTORS}
    return Tables(
        motors, commands, source.table(schemas.SCALE_SAMPLE), source.table(schemas.MODEL_PREDICTION)
    )


def _bounds(times: np.ndarray, start_ns: int, end_ns: int) -> slice:
    lo = int(np.searchsorted(times, start_ns, side="left"))
    hi = int(np.searchsorted(times, end_ns, side="right"))
    return slice(lo, hi)


def window_samples(
    tables: Tables, start_ns: int, end_ns: int, stable_only: bool
) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Times and forces of the scale samples inside [start_ns, end_ns] (stable ones only if
    asked), finite forces only."""
    scale = tables.scale
    if scale is None or scale.empty:
        return (), ()
    times = scale["log_time_ns"].to_numpy(dtype=np.int64)
    inside = _bounds(times, start_ns, end_ns)
    force = scale["force_n"].to_numpy(dtype=np.float64, na_value=np.nan)[inside]
    keep = np.isfinite(force)
    if stable_only and "stable" in scale:
        keep &= scale["stable"].to_numpy(dtype=bool, na_value=False)[inside]
    return tuple(int(t) for t in times[inside][keep]), tuple(float(f) for f in force[keep])


def live_predictions(
    tables: Tables, configuration: str, start_ns: int, end_ns: int
) -> tuple[np.ndarray, np.ndarray]:
    """Times and scale forces of the log's ``/model/prediction`` of ``configuration`` inside
    [start_ns, end_ns]."""
    live = tables.live
    if live is None or live.empty:
        return np.empty(0, dtype=np.int64), np.empty(0)
    times = live["log_time_ns"].to_numpy(dtype=np.int64)
    mask = (times >= start_ns) & (times <= end_ns)
    if "configuration" in live:
        mask &= (live["configuration"].astype(object) == configuration).to_numpy(dtype=bool)
    values = live["scale_force_n"].to_numpy(dtype=np.float64, na_value=np.nan)
    return times[mask], values[mask]


def series(
    frame: pd.DataFrame, column: str, t0: int, t1: int, decimate: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of ``column`` inside [t0, t1], thinned to ``TRACE_POINTS_MAX`` points."""
    times = frame["log_time_ns"].to_numpy(dtype=np.int64)
    inside = _bounds(times, t0, t1)
    values = frame[column].to_numpy(dtype=np.float64, na_value=np.nan)[inside]
    times = times[inside]
    if decimate and len(times) > TRACE_POINTS_MAX:
        stride = math.ceil(len(times) / TRACE_POINTS_MAX)
        times, values = times[::stride], values[::stride]
    return times, values


def latest_before(
    steps: Sequence[PlanStep], index: int, kinds: tuple[type[PlanStep], ...]
) -> PlanStep | None:
    """The last step of one of ``kinds`` before plan index ``index``."""
    found = None
    for step in steps:
        if step.index >= index:
            break
        if isinstance(step, kinds):
            found = step
    return found


def repeat_groups(steps: Sequence[PlanStep]) -> dict[int | None, list[PlanStep]]:
    """The steps of each repeat; sampling outside any repeat counts as a repeat of its own
    (None). Steps outside repeats that sample nothing belong to none."""
    groups: dict[int | None, list[PlanStep]] = {}
    for step in steps:
        if step.repeat is not None or isinstance(step, SampleScaleStep):
            groups.setdefault(step.repeat, []).append(step)
    return groups


@dataclass(frozen=True)
class Span:
    """When a group of steps ran, from their events."""

    started: bool  # some step started
    ok: bool  # every step ended well (true for no steps)
    all_ended: bool  # every step has an end event
    first_start_ns: int | None
    last_end_ns: int | None

    @property
    def duration_s(self) -> float:
        """From the first start to the last end (0 when either is missing), s."""
        if self.first_start_ns is None or self.last_end_ns is None:
            return 0.0
        return (self.last_end_ns - self.first_start_ns) / 1e9


def span(steps: Sequence[PlanStep], events: Mapping[int, StepEvents]) -> Span:
    """The span of ``steps`` in the log."""
    found = [e for s in steps if (e := events.get(s.index)) is not None]
    starts = [e.start_ns for e in found if e.start_ns is not None]
    ends = [e.end_ns for e in found if e.end_ns is not None]
    return Span(
        started=bool(starts),
        ok=len(found) == len(steps) and all(e.ok for e in found),
        all_ended=len(ends) == len(steps),
        first_start_ns=_extreme(min, starts),
        last_end_ns=_extreme(max, ends),
    )


def _extreme(pick: Callable[[list[int]], int], values: list[int]) -> int | None:
    return pick(values) if values else None

"""The time series of one repeat for its plot: reported and commanded currents, the scale, the
kept samples and the sampled windows, in seconds from the repeat's first step."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from benchrig.plan import PlanStep
from benchrig.record.columns import Columns
from benchrig.report.gather import Span, Tables, series, span
from benchrig.report.results import RepeatResult, RepeatTrace
from benchrig.report.source import RunSource

Series = tuple[dict[str, np.ndarray], dict[str, np.ndarray]]


def _seconds(times_ns: np.ndarray, t0: int) -> np.ndarray:
    return (times_ns - t0) / 1e9


def _currents(frames: Mapping[str, Columns], t0: int, t1: int) -> Series:
    """Reported current per motor: (times s, values A)."""
    times, values = {}, {}
    for motor, frame in frames.items():
        t, v = series(frame, "current_a", t0, t1)
        times[motor], values[motor] = _seconds(t, t0), v
    return times, values


def _commanded(frames: Mapping[str, Columns | None], t0: int, t1: int) -> Series:
    """Commanded current per motor where a command was one: (times s, values A)."""
    times, values = {}, {}
    for motor, frame in frames.items():
        if frame is None or "current_a" not in frame:
            times[motor], values[motor] = np.empty(0), np.empty(0)
            continue
        t, v = series(frame, "current_a", t0, t1)
        keep = np.isfinite(v)
        times[motor], values[motor] = _seconds(t[keep], t0), v[keep]
    return times, values


def _trace_end(ran: Span, t0: int, log_end_ns: int | None) -> int:
    """The repeat's last end event; for a repeat cut short, the end of the log."""
    t1 = max(t0, ran.last_end_ns or t0)
    if not ran.all_ended:
        t1 = max(t1, log_end_ns or t1)
    return t1


def _scale(frame: Columns | None, t0: int, t1: int) -> tuple[np.ndarray, np.ndarray]:
    """Every scale sample inside [t0, t1] (not thinned: each reading is a point)."""
    if frame is None:
        return np.empty(0, dtype=np.int64), np.empty(0)
    return series(frame, "force_n", t0, t1, decimate=False)


def repeat_trace(
    source: RunSource,
    tables: Tables,
    configuration: str,
    steps: Sequence[PlanStep],
    result: RepeatResult,
) -> RepeatTrace | None:
    """The repeat's series for its plot, or None if it never started. A repeat cut short is
    drawn up to the end of the log."""
    ran = span(steps, source.events)
    t0 = ran.first_start_ns
    if t0 is None:
        return None
    t1 = _trace_end(ran, t0, source.end_ns)
    motor_t, current = _currents(tables.motors, t0, t1)
    command_t, command = _commanded(tables.commands, t0, t1)
    scale_t, scale_v = _scale(tables.scale, t0, t1)
    windows = result.windows
    kept_t = np.array([t for w in windows for t in w.sample_times_ns], dtype=np.int64)
    return RepeatTrace(
        configuration=configuration,
        repeat=result.repeat,
        t0_ns=t0,
        motor_t_s=motor_t,
        current_a=current,
        command_t_s=command_t,
        command_current_a=command,
        scale_t_s=_seconds(scale_t, t0),
        scale_n=scale_v,
        kept_t_s=_seconds(kept_t, t0),
        kept_n=np.array([v for w in windows for v in w.samples_n]),
        windows_s=tuple(((w.start_ns - t0) / 1e9, (w.end_ns - t0) / 1e9) for w in windows),
        predicted_scale_n=result.predicted_scale_n,
    )

"""Gather: what one log holds for the analysis, found by time and by plan step.

The tables the analysis reads, the sampling windows of a step (its span for a serial scale;
for readings a person typed, the interval of each kept reading), the scale samples and live
predictions inside a window, time series for plots, which steps belong to which repeat, and
when a group of steps ran. Nothing here summarises or judges (``benchrig.report.analysis`` does).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from benchrig.model.legs import joint_map
from benchrig.plan import MOTORS, ClampStep, PlanStep, RampCurrentStep, SampleScaleStep
from benchrig.record import schemas
from benchrig.record.columns import Columns, empty_table
from benchrig.report.source import RunSource, StepEvents

#: Longest series drawn per motor and repeat (decimated by a fixed stride beyond).
TRACE_POINTS_MAX = 500
#: A typed reading answered faster than this after its prompt appeared (faster than a person
#: reads a display: piped answers) is judged over the hold it belongs to instead, s.
READING_WINDOW_MIN_S = 0.1

_EMPTY_STATES = Columns(
    empty_table(pa.schema([("position_rad", pa.float64()), ("current_a", pa.float64())])),
    {"log_time_ns": np.empty(0, dtype=np.int64)},
)


@dataclass(frozen=True)
class Tables:
    """The topics the analysis reads (motor states always present, maybe empty)."""

    motors: dict[str, Columns]
    commands: dict[str, Columns | None]
    scale: Columns | None
    live: Columns | None
    prompts: Columns | None = None

    @property
    def has_motors(self) -> bool:
        """Every motor reported at least one state."""
        return all(len(frame) for frame in self.motors.values())


def read_tables(source: RunSource, leg: str = "") -> Tables:
    """The motor states and commands (of ``leg``'s motors, by joint), the scale samples and the
    live predictions of a log."""
    motors = {}
    names = joint_map(leg)
    for motor in MOTORS:
        frame = source.table(schemas.motor_state_topic(names[motor]))
        motors[motor] = frame if frame is not None else _EMPTY_STATES
    commands = {m: source.table(schemas.motor_command_topic(names[m])) for m in MOTORS}
    return Tables(
        motors,
        commands,
        source.table(schemas.SCALE_SAMPLE),
        source.table(schemas.MODEL_PREDICTION),
        source.table(schemas.PROTOCOL_PROMPT),
    )


@dataclass(frozen=True)
class SamplingWindow:
    """Where the evidence of one sampling window is: the motor states over [start_ns, end_ns],
    the scale samples over [samples_from_ns, samples_to_ns]; ``peak``: the samples are
    peak-hold values, compared with the largest prediction of the window."""

    start_ns: int
    end_ns: int
    samples_from_ns: int
    samples_to_ns: int
    peak: bool = False


@dataclass(frozen=True)
class StepWindows:
    """The windows of one ``sample_scale`` step that ended well, and how many of its planned
    readings are missing (typed readings skipped, or not asked: never invented)."""

    windows: tuple[SamplingWindow, ...]
    missing: int = 0


def step_windows(
    tables: Tables, steps: Sequence[PlanStep], events: Mapping[int, StepEvents], step: PlanStep
) -> StepWindows | None:
    """The windows of ``step``: one per kept typed reading, else the step's span. None when the
    step did not end well.

    A typed reading's window runs from its prompt appearing to its answer (or to the hold limit
    ramping the current down); an answer faster than a person reads a display is judged over
    the hold it belongs to (from the end of the ramp before it); a peak-hold reading over the
    whole pull since the foot was clamped (the peak hold is reset at the clamp).
    """
    event = events.get(step.index)
    if event is None or not event.ok or event.start_ns is None or event.end_ns is None:
        return None
    typed = _typed_readings(tables.prompts, step.index)
    if typed is None:
        whole = SamplingWindow(event.start_ns, event.end_ns, event.start_ns, event.end_ns)
        return StepWindows((whole,))
    peak = isinstance(step, SampleScaleStep) and step.params.peak
    hold_start = _end_of_last(steps, events, step, RampCurrentStep, event.start_ns)
    if peak:
        hold_start = _end_of_last(steps, events, step, ClampStep, hold_start)
    windows = tuple(_reading_window(reading, hold_start, peak) for reading in typed)
    planned = step.params.samples if isinstance(step, SampleScaleStep) else None
    return StepWindows(windows, max(0, (planned or len(windows)) - len(windows)))


def _typed_readings(
    prompts: Columns | None, step_index: int
) -> list[tuple[int, int, int | None]] | None:
    """(asked, answered, held until) of the readings typed for a step and not undone; None
    when the step asked for no typed reading (a serial scale, or a log from before)."""
    if prompts is None or prompts.empty or not set(prompts.names) >= _TYPED_COLUMNS:
        return None
    rows = prompts.rows(prompts.equals("step", step_index))
    if not rows.equals("expects", "reading").any():
        return None
    undoes = rows.rows(rows.equals("outcome", "undo")).objects("undoes_ns")
    undone = {int(t) for t in undoes if t is not None}
    kept = rows.rows(rows.equals("outcome", "reading"))
    return [
        (int(asked), int(answered), None if until is None else int(until))
        for asked, answered, until in zip(
            kept.objects("asked_ns"),
            kept.objects("answered_ns"),
            kept.objects("held_until_ns"),
            strict=True,
        )
        if int(answered) not in undone
    ]


#: The prompt fields a log of typed readings has.
_TYPED_COLUMNS = {"step", "outcome", "expects", "asked_ns", "answered_ns"}


def _end_of_last(
    steps: Sequence[PlanStep],
    events: Mapping[int, StepEvents],
    step: PlanStep,
    kind: type[PlanStep],
    fallback: int,
) -> int:
    """When the last step of ``kind`` before ``step`` in its configuration ended (the hold's
    current reached after a ramp; the pull's start after a clamp), else ``fallback``."""
    same = [s for s in steps if s.configuration == step.configuration]
    before = latest_before(same, step.index, (kind,))
    end = events.get(before.index) if before is not None else None
    return end.end_ns if end is not None and end.end_ns is not None else fallback


def _reading_window(
    reading: tuple[int, int, int | None], hold_start_ns: int, peak: bool
) -> SamplingWindow:
    asked, answered, held_until = reading
    end = answered if held_until is None else min(answered, held_until)
    start = asked
    if peak or (end - start) < READING_WINDOW_MIN_S * 1e9:
        start = min(start, hold_start_ns)
    return SamplingWindow(start, max(start, end), answered, answered, peak)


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
    times = scale.log_time_ns
    inside = _bounds(times, start_ns, end_ns)
    force = scale.floats("force_n")[inside]
    keep = np.isfinite(force)
    if stable_only and "stable" in scale:
        keep &= scale.bools("stable")[inside]
    return tuple(int(t) for t in times[inside][keep]), tuple(float(f) for f in force[keep])


def live_predictions(
    tables: Tables, configuration: str, start_ns: int, end_ns: int
) -> tuple[np.ndarray, np.ndarray]:
    """Times and scale forces of the log's ``/model/prediction`` of ``configuration`` inside
    [start_ns, end_ns]."""
    live = tables.live
    if live is None or live.empty:
        return np.empty(0, dtype=np.int64), np.empty(0)
    times = live.log_time_ns
    mask = (times >= start_ns) & (times <= end_ns)
    if "configuration" in live:
        mask &= live.equals("configuration", configuration)
    values = live.floats("scale_force_n")
    return times[mask], values[mask]


def series(
    frame: Columns, column: str, t0: int, t1: int, decimate: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of ``column`` inside [t0, t1], thinned to ``TRACE_POINTS_MAX`` points."""
    times = frame.log_time_ns
    inside = _bounds(times, t0, t1)
    values = frame.floats(column)[inside]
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

"""How many indicator lines a ``wait_stable`` scale sample reads: predicted from the indicator.

The runner keeps only the lines the indicator flags stable (ST) until it has the samples it was
asked for. An indicator flags ST once its display moved at most one step over its last
``stable_samples`` lines; the display is the load settling towards the cable tension (first
order, ``settle_time_constant_s``), plus the load cell's noise, rounded to the display step.
Right after a current ramp the display is still climbing, so the first lines are unstable, and
even a steady load reads unstable when noise carries it across a rounding boundary twice.

The number of lines read is predicted from those stated properties of the indicator (for the
twin: the rig file's ``sim.scale`` section, which the twin itself runs on) and the force the
plan predicts at each ramp's end: the lines are simulated as the indicator makes them, over
many draws of the noise and of the line phase, with a fixed seed so the plan is reproducible.
Nothing here is fitted to a run; a scale whose settling is not stated (hardware) counts no
unstable lines.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from benchrig.plan import PlanStep, RampCurrentStep
from benchrig.protocol.rig_schema import Rig
from benchrig.units import STANDARD_GRAVITY_M_S2

#: Nominal rate of a crane scale's indicator (lines per second).
SCALE_RATE_HZ = 10.0
#: The twin indicator's defaults (``benchrig.sim.ScaleParams``; a test holds them equal):
#: settling time constant (s), load-cell noise (N, standard), lines the ST flag looks back on.
TWIN_SETTLE_S = 0.3
TWIN_NOISE_N = 0.3
TWIN_STABLE_SAMPLES = 3

#: Noise draws the expected count is averaged over (its standard error is a few hundredths of
#: a line), at this many line phases spread evenly over one period.
TRIALS = 2000
PHASES = 20
#: The indicator's filter is started this many time constants before the sample (it has
#: forgotten its state by then: e^-10).
HISTORY_TIME_CONSTANTS = 10.0


@dataclass(frozen=True)
class Indicator:
    """A crane scale's indicator as a stable-sample wait sees it (SI units)."""

    rate_hz: float
    settle_time_constant_s: float = 0.0
    noise_n: float = 0.0
    resolution_n: float = 0.980665
    stable_samples: int = 1

    @property
    def settles(self) -> bool:
        """Its display can be unstable (it lags the load, or noise moves it)."""
        return self.settle_time_constant_s > 0.0 or self.noise_n > 0.0


@dataclass(frozen=True)
class ForceSegment:
    """The cable tension over one plan step: linear from ``from_n`` to ``to_n``."""

    duration_s: float
    from_n: float
    to_n: float


def _tension_at(segments: Sequence[ForceSegment], t_s: np.ndarray) -> np.ndarray:
    """The tension at times ``t_s`` (s, 0 = the sample's start, negative = before it): linear
    between the segments' ends (a segment starts where the one before it ended), the first
    one's start level before them and the last one's end level after."""
    durations = np.array([s.duration_s for s in segments])
    knots_s = np.concatenate(([0.0], np.cumsum(durations))) - durations.sum()
    levels = np.array([segments[0].from_n, *(s.to_n for s in segments)])
    return np.asarray(np.interp(t_s, knots_s, levels), dtype=np.float64)


def expected_lines(
    indicator: Indicator, history: Sequence[ForceSegment], samples: int, timeout_s: float
) -> float:
    """The mean number of lines read after the flush (and the line it drops) until ``samples``
    stable ones are kept (at most the lines of ``timeout_s``), the tension following
    ``history`` up to the sample."""
    if not indicator.settles or not history:
        return float(samples)
    recent: list[ForceSegment] = []
    horizon_s = HISTORY_TIME_CONSTANTS * indicator.settle_time_constant_s
    for seg in reversed(history):  # what the indicator still remembers
        recent.insert(0, seg)
        horizon_s -= seg.duration_s
        if horizon_s <= 0.0:
            break
    return _simulated_lines(indicator, tuple(recent), samples, timeout_s)


@functools.lru_cache(maxsize=256)
def _simulated_lines(
    indicator: Indicator, history: tuple[ForceSegment, ...], samples: int, timeout_s: float
) -> float:
    """``expected_lines`` over the recent history (the repeats of a protocol share it)."""
    period = 1.0 / indicator.rate_hz
    before = math.ceil(HISTORY_TIME_CONSTANTS * indicator.settle_time_constant_s / period)
    before = max(before, indicator.stable_samples)
    after = max(math.ceil(timeout_s / period), samples)
    # The flush drops the line under way (line 0, at a phase into the sample spread evenly
    # over one period); the lines after it are read. The load's settling depends on the phase
    # alone, the noise is drawn for each trial.
    phase = (np.arange(PHASES) + 0.5) / PHASES * period
    k = np.arange(-before, after + 1)
    target = _tension_at(history, phase[:, None] + k * period)
    tau = indicator.settle_time_constant_s
    alpha = 1.0 - math.exp(-period / tau) if tau > 0.0 else 1.0
    settled = np.empty_like(target)
    level = target[:, 0]
    for j in range(k.size):
        level = level + (target[:, j] - level) * alpha
        settled[:, j] = level
    filtered = np.repeat(settled, TRIALS // PHASES, axis=0)
    rng = np.random.default_rng(0)
    noisy = filtered + rng.normal(0.0, indicator.noise_n, filtered.shape)
    shown = np.round(noisy / indicator.resolution_n)
    n, cols = indicator.stable_samples, shown.shape[1]
    high, low = shown[:, n - 1 :], shown[:, n - 1 :]
    for back in range(1, n):  # the display over each line's last n lines
        high = np.maximum(high, shown[:, n - 1 - back : cols - back])
        low = np.minimum(low, shown[:, n - 1 - back : cols - back])
    stable = high - low <= 1.0  # column i: line i + n - 1 - before
    kept = np.cumsum(stable[:, before - indicator.stable_samples + 2 :], axis=1)
    done = kept >= samples
    lines = np.where(done.any(axis=1), done.argmax(axis=1) + 1, after)
    return float(lines.mean())


def tension_history(steps: Sequence[PlanStep]) -> list[ForceSegment]:
    """The cable tension the plan predicts over ``steps``: each current ramp takes it linearly
    to the scale reading predicted at the ramp's end, every other step holds it."""
    level = 0.0
    segments = []
    for step in steps:
        if isinstance(step, RampCurrentStep):
            segments.append(ForceSegment(step.duration_s, level, step.params.predicted_scale_n))
            level = step.params.predicted_scale_n
        else:
            segments.append(ForceSegment(step.duration_s, level, level))
    return segments


def indicator_of(rig: Rig) -> Indicator:
    """The rig's indicator: on a simulated rig with a serial scale the twin's, as the runner
    builds it (the rig file's ``sim.scale`` over the twin's defaults, the display step the
    rig's scale resolution); otherwise only its nominal line rate, its settling not being
    stated."""
    if not (rig.simulated and rig.scale.kind == "serial"):
        return Indicator(rate_hz=SCALE_RATE_HZ)
    given = (rig.sim or {}).get("scale") or {}
    given = given if isinstance(given, dict) else {}  # the runner refuses it with a message
    resolution_kg = given.get("resolution_kg", rig.scale.resolution / STANDARD_GRAVITY_M_S2)
    return Indicator(
        rate_hz=float(given.get("rate_hz", SCALE_RATE_HZ)),
        settle_time_constant_s=float(given.get("settle_time_constant_s", TWIN_SETTLE_S)),
        noise_n=float(given.get("noise_n", TWIN_NOISE_N)),
        resolution_n=float(resolution_kg) * STANDARD_GRAVITY_M_S2,
        stable_samples=int(given.get("stable_samples", TWIN_STABLE_SAMPLES)),
    )

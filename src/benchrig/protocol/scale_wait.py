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

#: Noise and line-phase draws the expected count is averaged over (its standard error is a few
#: hundredths of a line).
TRIALS = 2000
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
    """The tension at times ``t_s`` (s, 0 = the sample's start, negative = before it); the last
    segment's end level after it and the first one's start level before them all."""
    ends = np.cumsum([s.duration_s for s in segments])
    starts = ends - np.array([s.duration_s for s in segments])
    ends, starts = ends - ends[-1], starts - ends[-1]
    out = np.full_like(t_s, segments[-1].to_n)
    for seg, t0, t1 in zip(reversed(segments), starts[::-1], ends[::-1], strict=True):
        inside = (t_s >= t0) & (t_s < t1)
        frac = (t_s - t0) / seg.duration_s if seg.duration_s > 0 else 0.0
        out = np.where(inside, seg.from_n + (seg.to_n - seg.from_n) * frac, out)
    return np.where(t_s < starts[0], segments[0].from_n, out)


def expected_lines(
    indicator: Indicator, history: Sequence[ForceSegment], samples: int, timeout_s: float
) -> float:
    """The mean number of lines read after the flush (and the line it drops) until ``samples``
    stable ones are kept (at most the lines of ``timeout_s``), the tension following
    ``history`` up to the sample."""
    if not indicator.settles or not history:
        return float(samples)
    period = 1.0 / indicator.rate_hz
    before = math.ceil(HISTORY_TIME_CONSTANTS * indicator.settle_time_constant_s / period)
    before = max(before, indicator.stable_samples)
    after = max(math.ceil(timeout_s / period), samples)
    rng = np.random.default_rng(0)
    # The flush drops the line under way (line 0, a uniform phase into the sample); the lines
    # after it are read.
    phase = rng.uniform(0.0, period, TRIALS)
    k = np.arange(-before, after + 1)
    target = _tension_at(history, phase[:, None] + k * period)
    tau = indicator.settle_time_constant_s
    alpha = 1.0 - math.exp(-period / tau) if tau > 0.0 else 1.0
    filtered = np.empty_like(target)
    level = target[:, 0]
    for j in range(k.size):
        level = level + (target[:, j] - level) * alpha
        filtered[:, j] = level
    noisy = filtered + rng.normal(0.0, indicator.noise_n, filtered.shape)
    shown = np.round(noisy / indicator.resolution_n)
    window = np.lib.stride_tricks.sliding_window_view(shown, indicator.stable_samples, axis=1)
    stable = (window.max(axis=2) - window.min(axis=2)) <= 1.0  # column i: line i + n - 1 - before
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

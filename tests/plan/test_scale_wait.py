"""A stable scale sample's wait is predicted from the indicator it waits on: the twin indicator,
driven through the same tension history, reads as many lines as the prediction says."""

from __future__ import annotations

import math
import statistics
from dataclasses import fields

import pytest

from benchrig.protocol import estimate, scale_wait
from benchrig.protocol.scale_wait import ForceSegment, Indicator, expected_lines
from benchrig.sim import ScaleParams
from benchrig.sim.scale_twin import ScaleTwin

TWIN = Indicator(rate_hz=10.0, settle_time_constant_s=0.3, noise_n=0.3, stable_samples=3)
#: A pull as pull_force makes it: at rest, a 0.8 s ramp to 28 N, a 0.3 s hold.
PULL = [ForceSegment(2.0, 0.0, 0.0), ForceSegment(0.8, 0.0, 28.0), ForceSegment(0.3, 28.0, 28.0)]


class _Cable:
    """The load the twin indicator reads: the tension of ``segments`` at the clock's time."""

    def __init__(self, segments: list[ForceSegment]) -> None:
        self.segments = segments
        self.t_s = 0.0  # since the first segment's start

    def cable_tension_n(self) -> float:
        t = self.t_s
        for seg in self.segments:
            if t < seg.duration_s:
                return seg.from_n + (seg.to_n - seg.from_n) * t / seg.duration_s
            t -= seg.duration_s
        return self.segments[-1].to_n

    def now_s(self) -> float:
        return self.t_s


def _twin_lines(segments: list[ForceSegment], samples: int, seed: int) -> int:
    """Lines the runner reads from the twin indicator: the flush drops the line under way,
    then lines until ``samples`` stable ones."""
    cable = _Cable(segments)
    params = ScaleParams(seed=seed)
    twin = ScaleTwin(cable, params)  # type: ignore[arg-type]  # only the tension is read
    try:
        period = 1.0 / params.rate_hz
        start = sum(s.duration_s for s in segments)
        cable.t_s = (seed * 0.618 % 1.0) * period  # lines at a phase of their own
        while cable.t_s < start:
            twin.sample(period)
            cable.t_s += period
        twin.sample(period)  # the line the flush drops
        cable.t_s += period
        read = kept = 0
        while kept < samples:
            read += 1
            kept += b"ST" in twin.sample(period)[:2]
            cable.t_s += period
        return read
    finally:
        twin.close()


def test_the_defaults_are_the_twin_indicator_s():
    twin = ScaleParams()
    assert twin.rate_hz == scale_wait.SCALE_RATE_HZ
    assert twin.settle_time_constant_s == scale_wait.TWIN_SETTLE_S
    assert twin.noise_n == scale_wait.TWIN_NOISE_N
    assert twin.stable_samples == scale_wait.TWIN_STABLE_SAMPLES
    assert {"rate_hz", "settle_time_constant_s", "noise_n", "stable_samples"} <= {
        f.name for f in fields(ScaleParams)
    }


def test_the_prediction_is_what_the_twin_indicator_reads():
    predicted = expected_lines(TWIN, PULL, 3, timeout_s=3.0)
    read = [_twin_lines(PULL, 3, seed) for seed in range(200)]
    mean, spread = statistics.fmean(read), statistics.stdev(read)
    assert predicted > 3.5  # right after the ramp the display is still climbing
    assert predicted == pytest.approx(mean, abs=3 * spread / math.sqrt(len(read)) + 0.05)


def test_a_settled_load_reads_fewer_lines_than_one_just_ramped():
    settled = [*PULL[:-1], ForceSegment(3.0, 28.0, 28.0)]
    after_ramp = expected_lines(TWIN, PULL, 3, timeout_s=3.0)
    after_hold = expected_lines(TWIN, settled, 3, timeout_s=3.0)
    assert after_hold < after_ramp - 0.5
    assert after_hold >= 3.0


def test_an_indicator_that_neither_lags_nor_wavers_reads_one_line_a_sample():
    still = Indicator(rate_hz=10.0)
    assert expected_lines(still, PULL, 3, timeout_s=3.0) == 3.0
    assert estimate.sample_scale_s(3, None) == pytest.approx(0.35)
    assert estimate.sample_scale_s(3, None, lines=4.2) == pytest.approx(0.47)


def test_a_wait_that_cannot_end_counts_the_timeout():
    wavering = Indicator(rate_hz=10.0, noise_n=5.0, stable_samples=3)  # five display steps
    lines = expected_lines(wavering, PULL, 3, timeout_s=1.0)
    assert 3.0 < lines <= 10.0

"""The fit on synthetic calibration runs through the real model (``synthetic.py``): it recovers
a bench that differs from its rig file, its 95 % intervals cover the truth about 95 % of the
time and are as wide as the estimates' real scatter, a robust loss resists an outlying reading,
and parameters the data cannot separate are refused with their names."""

from __future__ import annotations

import math

import calib_synth as syn
import numpy as np
import pytest
from scipy import stats

from benchrig.calibrate import BenchValues, FitRequest, UnidentifiableError, fit
from benchrig.calibrate.fit import Fit
from benchrig.calibrate.samples import SampleSet

ALL = FitRequest(("torque_constant", "friction", "offset"))
TRUE = syn.truth(kt=0.702, friction=0.05, offset_a_deg=0.5, offset_d_deg=-0.3)
SEEDS = 60


def _fit(samples: SampleSet, request: FitRequest = ALL, loss: str = "linear") -> Fit:
    start = BenchValues.of_rig(samples.motors, samples.budget)
    return fit(samples, request, start, loss)  # type: ignore[arg-type]


def test_recovers_the_bench_within_its_intervals() -> None:
    found = _fit(syn.samples(TRUE, seed=11))
    truth = TRUE.vector(found.free)
    for p, (lo, hi), value in zip(found.free, found.ci95, truth, strict=True):
        assert lo <= value <= hi, f"{p.name}: truth {value:.5f} outside [{lo:.5f}, {hi:.5f}]"
    # the rig's 0.78 N·m/A is far outside: the fit moved, it did not stay at its start
    assert found.ci95[0][1] < 0.78
    assert found.ci95[1][0] > 0.0  # friction found, not zero
    assert 0.2 < found.residual_rms_n < 0.6  # the scale's noise and display step, no misfit


@pytest.fixture(scope="module")
def many_fits() -> list[Fit]:
    return [_fit(syn.samples(TRUE, seed=seed)) for seed in range(SEEDS)]


def test_intervals_cover_the_truth_about_95_percent(many_fits: list[Fit]) -> None:
    truth = TRUE.vector(many_fits[0].free)
    # within 3 sigma of a binomial(SEEDS, 0.95); too wide intervals are also caught by the width
    lowest, highest = stats.binom.ppf([0.0015, 0.9985], SEEDS, 0.95) / SEEDS
    for j, p in enumerate(many_fits[0].free):
        covered = np.mean([f.ci95[j][0] <= truth[j] <= f.ci95[j][1] for f in many_fits])
        assert lowest <= covered <= highest, f"{p.name}: coverage {covered:.2f}"


def test_intervals_are_as_wide_as_the_scatter_of_the_estimates(many_fits: list[Fit]) -> None:
    """Coverage alone is met by intervals too wide: the stated u must be about the spread of
    the estimates over the seeds (60 seeds tell a sd to about ±9 %; the display's rounding makes
    the errors of readings of one force alike, which the covariance allows for on the safe side:
    measured 1.0 to 1.3 times the scatter on this design)."""
    estimates = np.array([f.theta for f in many_fits])
    stated = np.array([f.u for f in many_fits]).mean(axis=0)
    spread = estimates.std(axis=0, ddof=1)
    for p, s, e in zip(many_fits[0].free, stated, spread, strict=True):
        assert 0.8 < s / e < 1.5, f"{p.name}: stated u {s:.3g}, scatter {e:.3g}"
    bias = np.abs(estimates.mean(axis=0) - TRUE.vector(many_fits[0].free))
    assert np.all(bias < 3 * spread / math.sqrt(SEEDS) + 0.1 * spread)


def test_a_robust_loss_resists_an_outlying_reading() -> None:
    """One knocked reading in 216 moves plain least squares by several standard uncertainties;
    the soft_l1 fit hardly moves from its own fit of the clean data."""
    clean = syn.samples(TRUE, seed=3)
    clean_linear, clean_robust = _fit(clean), _fit(clean, loss="soft_l1")
    samples = syn.samples(TRUE, seed=3)
    samples.groups[0].measured_n[5] += 40.0  # a knock on the cable
    linear, robust = _fit(samples), _fit(samples, loss="soft_l1")
    moved_linear = np.abs(linear.theta - clean_linear.theta) / clean_linear.u
    moved_robust = np.abs(robust.theta - clean_robust.theta) / clean_robust.u
    assert moved_linear.max() > 2.0
    assert moved_robust.max() < 0.5
    assert linear.residual_rms_n > 2 * clean_linear.residual_rms_n


def test_per_motor_torque_constants_from_one_pose_and_one_level_are_refused() -> None:
    design = syn.Design(configurations=("baseline",), poses=(syn.POSES[0],), levels_a=(1.0,))
    samples = syn.samples(TRUE, seed=1, design=design)
    request = FitRequest(("torque_constant",), per_motor=True)
    with pytest.raises(UnidentifiableError) as raised:
        _fit(samples, request)
    message = str(raised.value)
    assert "torque_constant_nm_per_a.A" in message
    assert "torque_constant_nm_per_a.D" in message
    assert "poses" in message  # what run would separate them


def test_torque_constant_and_friction_from_one_level_are_refused() -> None:
    design = syn.Design(levels_a=(1.0,))
    with pytest.raises(UnidentifiableError, match="friction_nm") as raised:
        _fit(syn.samples(TRUE, seed=1, design=design), FitRequest())
    assert "current levels" in str(raised.value)


def test_the_same_data_fits_when_the_request_is_identifiable() -> None:
    """The refusal is about the request, not the data: one level still gives one torque
    constant (friction held at the rig's value)."""
    design = syn.Design(levels_a=(1.0,))
    found = _fit(syn.samples(TRUE, seed=1, design=design), FitRequest(("torque_constant",)))
    assert found.identifiability.identifiable
    assert len(found.free) == 1

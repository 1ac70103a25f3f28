"""The sensitivity of a pose: |grad max-F_x| / max-F_x, per metre of foot error."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchrig.model import preset
from benchrig.model.sensitivity import force_gradient, max_fx_at, relative_sensitivity_per_m


def test_gradient_matches_wider_differences():
    lengths = preset("baseline")
    x, y = 0.05, -0.15
    gx, gy = force_gradient(lengths, x, y)
    h = 1e-4
    assert float(gx) == pytest.approx(
        float(max_fx_at(lengths, x + h, y) - max_fx_at(lengths, x - h, y)) / (2 * h), rel=1e-3
    )
    assert float(gy) == pytest.approx(
        float(max_fx_at(lengths, x, y + h) - max_fx_at(lengths, x, y - h)) / (2 * h), rel=1e-3
    )


def test_sensitivity_predicts_the_change_of_a_1mm_step_along_the_gradient():
    lengths = preset("retracted-BC")
    x, y = 0.0, -0.12
    gx, gy = (float(g) for g in force_gradient(lengths, x, y))
    s = float(relative_sensitivity_per_m(lengths, x, y))
    step = 1e-3 * np.array([gx, gy]) / np.hypot(gx, gy)
    change = float(max_fx_at(lengths, x + step[0], y + step[1]) / max_fx_at(lengths, x, y)) - 1
    assert change == pytest.approx(s * 1e-3, rel=0.1)


@settings(max_examples=15, deadline=None)
@given(scale=st.floats(0.5, 3.0), x=st.floats(-0.02, 0.08), y=st.floats(-0.17, -0.10))
def test_sensitivity_scales_inversely_with_the_size_of_the_leg(scale, x, y):
    """F ~ 1/length and grad F ~ 1/length^2, so S(lambda L, lambda p) = S(L, p) / lambda."""
    lengths = preset("baseline")
    big = lengths.with_overrides(**{k: v * scale for k, v in lengths.as_dict().items()})
    s = relative_sensitivity_per_m(lengths, x, y)
    s_big = relative_sensitivity_per_m(big, x * scale, y * scale, step_m=2e-5 * scale)
    if np.isfinite(s):
        assert float(s_big) == pytest.approx(float(s) / scale, rel=1e-4)

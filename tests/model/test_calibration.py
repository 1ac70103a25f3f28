"""One calibration and torque model: angles and torques between the motor and the link frame."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchrig.errors import CalibrationError, InputError
from benchrig.model import Calibration, MotorModel

angles = st.floats(-20.0, 20.0, allow_nan=False)
directions = st.sampled_from([-1, 1])


@settings(max_examples=200, deadline=None)
@given(offset=angles, direction=directions, motor=angles)
def test_link_and_motor_angles_are_inverse(offset, direction, motor):
    cal = Calibration(offset, direction)
    link = cal.link_angle(motor)
    assert link == pytest.approx(offset + direction * motor)
    assert cal.motor_position(link) == pytest.approx(motor, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(direction=directions, value=angles)
def test_the_sign_flip_is_its_own_inverse(direction, value):
    cal = Calibration(0.3, direction)
    assert cal.to_link(cal.to_motor(value)) == value
    assert cal.to_link(value) == direction * value


def test_arrays_go_through_like_scalars():
    cal = Calibration(-math.pi / 2, -1)
    motor = np.array([0.0, 0.5, -1.0])
    np.testing.assert_allclose(cal.link_angle(motor), -math.pi / 2 - motor)
    np.testing.assert_allclose(cal.motor_position(cal.link_angle(motor)), motor, atol=1e-15)


def test_link_torque_is_direction_times_current_times_torque_constant():
    model = MotorModel(Calibration(0.0, -1), 0.78)
    assert model.motor_torque_nm(2.0) == pytest.approx(1.56)
    assert model.link_torque_nm(2.0) == pytest.approx(-1.56)
    assert model.current_a(model.motor_torque_nm(1.5)) == pytest.approx(1.5)
    np.testing.assert_allclose(model.link_torque_nm(np.array([1.0, -1.0])), [-0.78, 0.78])


def test_moving_the_encoder_zero_keeps_the_link_angle():
    cal = Calibration(1.0, -1)
    moved = cal.at_zero(0.25)
    assert moved.link_angle(0.0) == pytest.approx(cal.link_angle(0.25))
    assert moved.direction == -1


@pytest.mark.parametrize(
    ("make", "text"),
    [
        (lambda: Calibration(0.0, 0), "direction must be +1 or -1, got 0"),  # type: ignore[arg-type]
        (lambda: Calibration(math.nan, 1), "offset must be a finite angle"),
        (lambda: MotorModel(Calibration(0.0, 1), 0.0), "torque constant must be > 0 N·m/A"),
        (lambda: MotorModel(Calibration(0.0, 1), math.inf), "torque constant must be > 0 N·m/A"),
    ],
)
def test_impossible_models_are_refused_under_the_one_error_root(make, text):
    with pytest.raises(CalibrationError, match=re.escape(text)) as caught:
        make()
    assert isinstance(caught.value, InputError) and isinstance(caught.value, ValueError)

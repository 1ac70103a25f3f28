"""Physics of the simulated bench: the MIT law on free joints, the clamped leg's statics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchrig.devices import MitCommand
from benchrig.errors import DeviceError, RigError
from benchrig.model import Calibration, foot_force, forward_kinematics, jacobian, preset
from benchrig.sim import SimWorld, WorldParams


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t

    def tick(self, dt: float) -> None:
        self.t += dt


def world(**params) -> tuple[SimWorld, FakeClock]:
    clock = FakeClock()
    return SimWorld("baseline", params=WorldParams(**params), clock=clock), clock


def run(w: SimWorld, clock: FakeClock, seconds: float, dt: float = 0.001) -> list[float]:
    trace = []
    for _ in range(round(seconds / dt)):
        clock.tick(dt)
        trace.append(w.reading("A").position_rad)
    return trace


def test_position_command_is_followed_smoothly():
    w, clock = world()
    w.command("A", MitCommand(position_rad=0.5, kp=20.0, kd=0.5))
    trace = run(w, clock, 0.5)
    assert trace[-1] == pytest.approx(0.5, abs=1e-3)
    assert max(trace) < 0.5 * 1.05  # well damped: under 5 % overshoot
    steps = np.diff(trace)
    assert np.all(np.abs(steps) < 0.02)  # no jumps at 1 ms


@pytest.mark.parametrize("gap_s", [0.0005, 0.01, 1.0])
def test_stiff_gains_stay_stable_over_any_gap(gap_s):
    w, clock = world()
    w.command("A", MitCommand(position_rad=1.0, kp=500.0, kd=5.0))
    for _ in range(max(20, round(0.3 / gap_s))):
        clock.tick(gap_s)
        reading = w.reading("A")
        assert math.isfinite(reading.position_rad)
        assert abs(reading.position_rad) < 2.0
    assert w.reading("A").position_rad == pytest.approx(1.0, abs=0.05)


def test_torque_saturates_at_peak_current():
    w, clock = world()
    w.command("A", MitCommand(torque_nm=12.0))
    clock.tick(0.001)
    reading = w.reading("A")
    assert reading.current_a == pytest.approx(11.2)
    assert reading.torque_nm == pytest.approx(11.2 * 0.78)


def test_coulomb_friction_holds_a_small_torque():
    w, clock = world(friction_nm=0.1)
    w.command("A", MitCommand(torque_nm=0.05))
    run(w, clock, 0.2)
    assert w.reading("A").position_rad == 0.0
    w.command("A", MitCommand(torque_nm=0.3))
    run(w, clock, 0.2)
    assert w.reading("A").position_rad > 0.01


def test_clamped_foot_force_is_j_inverse_transpose_tau():
    w, clock = world()
    lengths = preset("baseline")
    q_a, q_d = w.link_angles()
    foot = w.clamp()
    state = forward_kinematics(lengths, q_a, q_d)
    assert foot == pytest.approx((float(state.foot[0]), float(state.foot[1])))
    w.command("A", MitCommand(torque_nm=1.0))
    w.command("D", MitCommand(torque_nm=-0.5))
    clock.tick(0.001)
    expected = foot_force(jacobian(lengths, state), 1.0, -0.5)
    assert w.foot_force_n() == pytest.approx((float(expected[0]), float(expected[1])), rel=1e-6)
    # Compliance: the joint yields tau / k from the clamp pose.
    assert w.reading("A").position_rad == pytest.approx(1.0 / 500.0, rel=1e-6)
    assert w.cable_tension_n() == pytest.approx(max(float(expected[0]), 0.0))


def test_direction_of_the_calibration_flips_the_link_torque():
    cal = {"A": Calibration(-2.6220141886630850, 1), "D": Calibration(0.0, -1)}
    clock = FakeClock()
    w = SimWorld("baseline", calibration=cal, clock=clock)
    assert w.link_angles() == pytest.approx((-2.6220141886630850, 0.0))
    state = forward_kinematics(preset("baseline"), *w.link_angles())
    w.clamp()
    w.command("D", MitCommand(torque_nm=1.0))
    clock.tick(0.001)
    flipped = w.foot_force_n()
    expected = foot_force(jacobian(preset("baseline"), state), 0.0, -1.0)
    assert flipped == pytest.approx((float(expected[0]), float(expected[1])), rel=1e-3)


def test_discrepancies_change_the_force():
    def fx(**params):
        w, clock = world(**params)
        w.clamp()
        w.command("A", MitCommand(torque_nm=1.0))
        w.command("D", MitCommand(torque_nm=1.0))
        clock.tick(0.001)
        return w.foot_force_n()[0], w

    ideal, _ = fx()
    weaker, _ = fx(torque_constant_error=0.9)
    rubbing, _ = fx(friction_nm=0.05)
    assert weaker == pytest.approx(0.9 * ideal)
    assert abs(rubbing) < abs(ideal)
    # The reported current does not show the Kt error: the firmware believes its Kt.
    _, w = fx(torque_constant_error=0.9)
    assert w.reading("A").current_a == pytest.approx(1.0 / 0.78)


def test_weak_motor_scales_one_joint():
    w, clock = world()
    w.clamp()
    w.set_weak("A", 0.7)
    w.command("A", MitCommand(torque_nm=1.0))
    w.command("D", MitCommand(torque_nm=1.0))
    clock.tick(0.001)
    w.advance()
    assert w.joints["A"].actual_torque_nm == pytest.approx(0.7 * 0.78 * (1.0 / 0.78))
    assert w.joints["D"].actual_torque_nm == pytest.approx(1.0)


def test_supply_current_limit_gives_paper_sized_forces():
    # The paper: baseline pull 58 ± 1 N with the supply limited to 1 A. At 24 V, 1 A and an
    # effective 0.26 Ω per motor, P = 24 W shared: I = sqrt(12 / 0.26) = 6.79 A each, 5.3 N·m.
    w, clock = world(bus_current_limit_a=1.0)
    lengths = preset("baseline")
    from benchrig.model import best_stance

    stance = best_stance(lengths, 0.08)
    cal = w.calibration
    w.set_link_angles(float(stance.start.q_a), float(stance.start.q_d))
    w.clamp()
    w.command("A", MitCommand(torque_nm=9.0))
    w.command("D", MitCommand(torque_nm=9.0))
    clock.tick(0.001)
    current = w.reading("A").current_a
    assert 2 * 0.26 * current**2 == pytest.approx(24.0, rel=1e-6)
    assert current == pytest.approx(math.sqrt(12 / 0.26))
    fx = w.foot_force_n()[0]
    assert 45.0 < fx < 75.0  # the size of the paper's 58 N
    assert cal is w.calibration


def test_over_temperature_trips_the_firmware():
    w, clock = world()
    w.command("A", MitCommand(torque_nm=1.0))
    w.force_temperature("A", 105.0)
    clock.tick(0.001)
    reading = w.reading("A")
    assert (reading.error, reading.current_a) == (1, 0.0)


def test_zero_keeps_the_link_angle():
    w, clock = world()
    w.command("A", MitCommand(position_rad=0.3, kp=30.0, kd=1.0))
    run(w, clock, 0.3)
    q_before = w.link_angles()
    w.set_zero("A")
    assert w.reading("A").position_rad == 0.0
    assert w.link_angles() == pytest.approx(q_before)


def test_lengths_cannot_change_while_clamped():
    w, _ = world()
    w.clamp()
    with pytest.raises(DeviceError, match="release it before changing link lengths"):
        w.set_lengths(N=0.2)
    w.release()
    assert w.set_lengths(N=0.2).N == 0.2


def test_each_joint_has_its_own_firmware_torque_constant():
    clock = FakeClock()
    w = SimWorld("baseline", torque_constants={"A": 0.78, "D": 0.9}, clock=clock)
    w.command("A", MitCommand(torque_nm=0.9))
    w.command("D", MitCommand(torque_nm=0.9))
    clock.tick(0.001)
    assert w.reading("A").current_a == pytest.approx(0.9 / 0.78)
    assert w.reading("D").current_a == pytest.approx(1.0)
    assert w.reading("D").torque_nm == pytest.approx(0.9)


def test_a_motor_the_twin_does_not_have_is_refused():
    calibration = {"A": Calibration(0.0), "D": Calibration(0.0), "left.A": Calibration(0.0)}
    with pytest.raises(RigError, match=r"motors A and D only, not left\.A"):
        SimWorld("baseline", calibration=calibration)
    with pytest.raises(RigError, match=r"motors A and D only, not left\.A"):
        SimWorld("baseline", torque_constants={"A": 0.78, "left.A": 0.78})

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


def _clamped_at_a_stance_start(**params: float) -> tuple[SimWorld, FakeClock]:
    w, clock = world(**params)
    from benchrig.model import inverse_kinematics

    start = inverse_kinematics(preset("baseline"), 0.03, -0.15)
    w.set_link_angles(float(start.q_a), float(start.q_d))
    w.clamp()
    return w, clock


def test_a_limited_supply_holds_the_stall_power_balance():
    # 24 V x 1 A = 24 W; two drivers draw 2.4 W each; at stall the rest is copper loss,
    # 2 x 3/2 x 0.3 ohm x I^2 = 19.2 W: I = 4.62 A each, whatever torque is asked for.
    w, clock = _clamped_at_a_stance_start(
        bus_current_limit_a=1.0, phase_resistance_ohm=0.3, driver_quiescent_w=2.4
    )
    w.command("A", MitCommand(torque_nm=9.0))
    w.command("D", MitCommand(torque_nm=-9.0))
    clock.tick(0.001)
    currents = [w.reading(m).current_a for m in ("A", "D")]
    assert currents[0] == pytest.approx(math.sqrt(19.2 / 0.9))
    assert currents[1] == pytest.approx(-currents[0])
    power = 2 * 2.4 + sum(1.5 * 0.3 * i * i for i in currents)
    assert power == pytest.approx(24.0 * 1.0)


def test_a_current_the_supply_can_feed_is_not_limited():
    # 1 A each: 2 x 2.4 W + 2 x 3/2 x 0.3 ohm x 1 A^2 = 5.7 W, far below 24 W.
    w, clock = _clamped_at_a_stance_start(bus_current_limit_a=1.0)
    w.command("A", MitCommand(torque_nm=0.78))
    w.command("D", MitCommand(torque_nm=0.78))
    clock.tick(0.001)
    assert w.reading("A").current_a == pytest.approx(1.0)
    unlimited, clock = _clamped_at_a_stance_start()
    unlimited.command("A", MitCommand(torque_nm=7.8))
    clock.tick(0.001)
    assert unlimited.reading("A").current_a == pytest.approx(10.0)  # no supply stated


def test_a_length_error_builds_every_setting_of_the_link_longer():
    w, _ = world()
    nominal_foot = w.foot_m()
    w.set_length_error("C", 0.002)
    assert w.lengths.C == pytest.approx(0.202)
    assert w.foot_m() != pytest.approx(nominal_foot, abs=1e-4)  # same joints, other foot
    assert w.set_lengths(C=0.15).C == pytest.approx(0.152)
    w.clamp()
    with pytest.raises(DeviceError, match="clamped"):
        w.set_length_error("C", 0.0)
    w.release()
    with pytest.raises(RigError, match="no link 'X'"):
        w.set_length_error("X", 0.001)
    with pytest.raises(RigError, match=r"link E as built would be -10\.0 mm"):
        w.set_length_error("E", -0.06)


def test_an_offset_error_moves_the_link_not_the_reading():
    w, _ = world()
    before = w.reading("A").position_rad, w.link_angles()[0]
    w.set_offset_error("A", math.radians(0.5))
    assert w.reading("A").position_rad == pytest.approx(before[0])
    assert w.link_angles()[0] == pytest.approx(before[1] + math.radians(0.5))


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

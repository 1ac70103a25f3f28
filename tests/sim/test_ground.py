"""The rail under a walking foot: what the crane scale in series with a dragged load reads, the
normal force of a leg on its vertical rail, the one-way carriage, and when the foot slips.

The foot is moved kinematically (a prescribed path), so each number is known from the physics
alone: the scale reads the load's kinetic friction while it slides, its static friction bounds
what it holds, the carriage's rolling friction is the foot's and not the scale's, and the foot
slips once the push exceeds its static friction times the normal force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchrig.devices import MitCommand
from benchrig.errors import DeviceError, RigError
from benchrig.model import (
    LinkLengths,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    joint_torques,
)
from benchrig.sim import SimWorld, WorldParams
from benchrig.sim.ground import (
    STANDARD_GRAVITY_M_S2,
    GroundParams,
    Load,
    RailGround,
    ground_params,
)

STANCE_Y = -0.15
DT = 2.5e-4
#: The rig's scale sign: a foot pushing towards -x tensions the cable.
DRAG_SIGN = -1
FIVE_LB_KG = 5 * 0.45359237


def rail(load: Load, **params: float) -> RailGround:
    values = {"engagement_m": 0.003, "lowering_s": 0.0, **params}
    return RailGround(GroundParams(**values), STANCE_Y + values["engagement_m"], load, DRAG_SIGN)


def stance(ground: RailGround, seconds: float, speed_m_s: float, y: float = STANCE_Y) -> None:
    """Push the foot along the stance line at ``speed_m_s`` (negative: the drag direction)."""
    x = 0.0
    for _ in range(round(seconds / DT)):
        x += speed_m_s * DT
        ground.step(DT, (x, y), (speed_m_s, 0.0))


def lift(ground: RailGround, seconds: float) -> None:
    for _ in range(round(seconds / DT)):
        ground.step(DT, (0.0, STANCE_Y + 0.02), (0.0, 0.0))


def test_the_scale_reads_the_loads_kinetic_friction_while_it_slides_not_its_weight():
    load = Load(FIVE_LB_KG, static_friction=0.6, kinetic_friction=0.5)
    ground = rail(load)
    stance(ground, 1.0, -0.05)
    assert ground.load_sliding
    assert ground.load_v == pytest.approx(-0.05, rel=0.05)
    weight = FIVE_LB_KG * STANDARD_GRAVITY_M_S2
    assert ground.tension_n == pytest.approx(0.5 * weight, rel=0.02)  # 11.1 N, not 22.2 N
    # The foot also drags the carriage on its bearing: it pushes more than the scale reads.
    normal = GroundParams().normal_force_n
    rolling = 0.005 * (normal + 0.4 * STANDARD_GRAVITY_M_S2)
    assert -ground.tangential_n == pytest.approx(ground.tension_n + rolling, abs=0.3)


def test_a_load_held_by_static_friction_does_not_move_and_the_scale_reads_the_push():
    load = Load(FIVE_LB_KG, static_friction=2.0, kinetic_friction=1.9)  # 44.5 N to break away
    ground = rail(load)
    x, speed = 0.0, -0.005
    while ground.tension_n < 30.0:  # push slowly into the cable up to 30 N
        x += speed * DT
        ground.step(DT, (x, STANCE_Y), (speed, 0.0))
    for _ in range(2000):  # then hold the foot still for half a second
        ground.step(DT, (x, STANCE_Y), (0.0, 0.0))
    assert ground.load_x == 0.0 and not ground.load_sliding
    assert ground.tension_n == pytest.approx(30.0, abs=1.0)  # the push, held: not 44.5 N


def test_the_load_breaks_away_at_its_static_friction_then_slides_at_its_kinetic():
    load = Load(FIVE_LB_KG, static_friction=1.2, kinetic_friction=1.1)
    ground = rail(load)
    peak, moved_at = 0.0, None
    for k in range(round(1.5 / DT)):
        ground.step(DT, (-0.03 * k * DT, STANCE_Y), (-0.03, 0.0))
        peak = max(peak, ground.tension_n)
        if moved_at is None and ground.load_sliding:
            moved_at = ground.tension_n
    weight = FIVE_LB_KG * STANDARD_GRAVITY_M_S2
    assert moved_at == pytest.approx(1.2 * weight, rel=0.02)  # breakaway: static friction
    assert peak >= 1.2 * weight
    assert ground.tension_n == pytest.approx(1.1 * weight, rel=0.03)  # then kinetic


def test_a_slack_or_unhooked_cable_reads_zero():
    ground = rail(Load())  # the carriage alone
    stance(ground, 0.5, -0.05)
    assert ground.tension_n == 0.0
    assert ground.carriage_v == pytest.approx(-0.05, rel=0.05)


def test_the_foot_carries_the_legs_weight_and_preload_however_hard_it_is_pushed_down():
    params = GroundParams(leg_mass_kg=1.5, preload_n=10.0, engagement_m=0.003, lowering_s=0.0)
    ground = RailGround(params, STANCE_Y + 0.003, Load(), DRAG_SIGN)
    for depth in (0.001, 0.003, 0.01, 0.03):  # deeper: the leg rises off its stop
        ground.step(DT, (0.0, STANCE_Y + 0.003 - depth), (0.0, 0.0))
        expected = min(params.contact_stiffness_n_per_m * depth, 1.5 * STANDARD_GRAVITY_M_S2 + 10)
        assert ground.normal_n == pytest.approx(expected)
    assert ground.foot_force_n()[1] == pytest.approx(-(1.5 * STANDARD_GRAVITY_M_S2 + 10.0))
    ground.step(DT, (0.0, STANCE_Y + 0.01), (0.0, 0.0))  # above the carriage: no contact
    assert ground.normal_n == 0.0 and not ground.contact


def test_the_leg_is_lowered_onto_the_carriage_gradually():
    params = GroundParams(engagement_m=0.003, lowering_s=0.4)
    ground = RailGround(params, STANCE_Y + 0.003, Load(), DRAG_SIGN)
    ground.step(0.1, (0.0, STANCE_Y), (0.0, 0.0))
    assert ground.normal_n == pytest.approx(0.25 * params.normal_force_n)
    ground.step(0.4, (0.0, STANCE_Y), (0.0, 0.0))
    assert ground.normal_n == pytest.approx(params.normal_force_n)


def test_the_foot_slips_once_its_push_exceeds_static_friction_times_the_normal_force():
    heavy = Load(FIVE_LB_KG, static_friction=1.2, kinetic_friction=1.1)  # 26.7 N to break away
    slippery = rail(heavy, foot_static_friction=0.1, foot_kinetic_friction=0.1)
    stance(slippery, 1.0, -0.05)
    normal = GroundParams().normal_force_n
    assert slippery.slips >= 1 and slippery.slipping
    assert -slippery.tangential_n == pytest.approx(0.1 * normal)  # sliding: mu_k x F_N
    assert slippery.load_x == 0.0  # the load never moved: the scale holds what the foot
    assert slippery.tension_n < 1.2 * FIVE_LB_KG * STANDARD_GRAVITY_M_S2  # could not break
    assert slippery.slip_distance_m == pytest.approx(0.05, rel=0.1)
    assert any(e.kind == "slip" for e in slippery.drain_events())
    grippy = rail(heavy)  # rubber on rubber: 1.2 x 31.8 N = 38 N of grip
    stance(grippy, 1.0, -0.05)
    assert grippy.slips == 0 and grippy.load_sliding


def test_the_carriage_runs_one_way_so_a_foot_swinging_back_scuffs_instead_of_kicking_it():
    ground = rail(Load())
    stance(ground, 0.3, -0.05)
    x_before = ground.carriage_x
    stance(ground, 0.3, +0.05)  # the foot pulled back along the rail while pressing
    assert ground.carriage_x <= x_before  # never back: it coasts a little on, then holds
    assert ground.carriage_x == pytest.approx(x_before, abs=2e-4)
    assert ground.carriage_v == 0.0
    assert ground.slips >= 1  # it slides on the held carriage
    lift(ground, 0.1)
    assert not ground.contact and ground.tangential_n == 0.0


def test_rail_events_say_contact_lift_off_and_slip_with_their_times():
    ground = rail(Load(), foot_static_friction=0.05, foot_kinetic_friction=0.05)
    stance(ground, 0.2, -0.05)
    lift(ground, 0.05)
    events = ground.drain_events()
    kinds = [e.kind for e in events]
    assert kinds[0] == "contact" and "slip" in kinds and kinds[-1] == "lift_off"
    times = [e.t_s for e in events]
    assert times == sorted(times) and times[-1] <= ground.t_s
    assert ground.drain_events() == []


def test_bad_ground_parameters_are_refused_with_the_field_named():
    with pytest.raises(RigError, match=r"sim\.ground: unknown parameter 'leg_mas'.*'leg_mass_kg'"):
        ground_params({"leg_mas": 1.0})
    with pytest.raises(RigError, match=r"sim\.ground\.preload_n: 'lots' is not a number"):
        ground_params({"preload_n": "lots"})
    with pytest.raises(RigError, match=r"foot_kinetic_friction 1\.3 above foot_static_friction"):
        ground_params({"foot_static_friction": 1.2, "foot_kinetic_friction": 1.3})
    with pytest.raises(RigError, match="must be a number >= 0"):
        ground_params({"carriage_mass_kg": -1})
    assert ground_params(None) == GroundParams()
    assert ground_params({"preload_n": 5}).normal_force_n == pytest.approx(
        1.2 * STANDARD_GRAVITY_M_S2 + 5
    )


def test_a_load_with_kinetic_above_static_friction_is_refused():
    with pytest.raises(RigError, match=r"kinetic friction 0\.8 above its static friction 0\.5"):
        Load(1.0, 0.5, 0.8)
    assert math.isclose(Load(2.0, 0.6, 0.5).weight_n, 2.0 * STANDARD_GRAVITY_M_S2)
    assert np.isfinite(Load().weight_n)


# -- the rail in the twin's world: the leg's motors carry the carriage's force -------------------


class FakeClock:
    def __init__(self) -> None:
        self.t = 10.0

    def __call__(self) -> float:
        return self.t


def _standing_world(load: Load) -> tuple[SimWorld, FakeClock]:
    """The rescue leg held stiffly at a stance point, lowered onto the carriage."""
    clock = FakeClock()
    lengths = LinkLengths(A=0.1, B=0.18, C=0.18, D=0.1, E=0.05, N=0.13)
    world = SimWorld(
        lengths, params=WorldParams(scale_sign=DRAG_SIGN), clock=clock, ground=GroundParams()
    )
    pose = inverse_kinematics(lengths, 0.12, STANCE_Y, "-+")
    world.set_link_angles(float(pose.q_a), float(pose.q_d))
    for joint in ("A", "D"):
        here = world.joints[joint].position_rad
        world.command(joint, MitCommand(here, 0.0, kp=160.0, kd=1.2))
    world.engage_ground(STANCE_Y + 0.003, load)
    return world, clock


def test_standing_on_the_carriage_the_motors_carry_the_legs_weight_through_the_jacobian():
    world, clock = _standing_world(Load())
    for _ in range(400):
        clock.t += 1e-3
        world.advance()
    fx, fy = world.foot_force_n()
    assert fy == pytest.approx(-GroundParams().normal_force_n)  # the weight and preload
    assert abs(fx) < 0.5
    q_a, q_d = world.link_angles()
    jac = jacobian(world.lengths, forward_kinematics(world.lengths, q_a, q_d, "down"))
    tau = [world.calibration[j].to_link(world.joints[j].actual_torque_nm) for j in ("A", "D")]
    np.testing.assert_allclose(tau, joint_torques(jac, np.array([fx, fy])), atol=0.05)
    assert world.cable_tension_n() == 0.0  # nothing hooked
    with pytest.raises(DeviceError, match="on the carriage"):
        world.clamp()
    with pytest.raises(DeviceError, match="on the carriage"):
        world.set_lengths(N=0.1)
    world.clear_ground()
    reading, _ = world.ground_reading() or (None, [])
    assert reading is not None and reading.contact  # its last state, once
    assert world.ground_reading() is None


def test_a_slippery_foot_fault_reaches_the_rail_now_and_later():
    from benchrig.sim import SimulatedBench

    with SimulatedBench(instant=True, faults=["foot_friction=0.1"]) as bench:
        params = bench.world.ground_params
        assert (params.foot_static_friction, params.foot_kinetic_friction) == (0.1, 0.1)
        bench.operator.set_ground(y=-0.2, mass_kg=1.0, static_friction=0.6, kinetic_friction=0.5)
        bench.arm_fault("foot_friction=0.3")
        assert bench.world.ground is not None
        assert bench.world.ground.params.foot_static_friction == 0.3
        assert "surface at -197.0 mm" in bench.operator.transcript[0][1]


def _touch_down(monkeypatch: pytest.MonkeyPatch, curvature_m: float) -> tuple[float, float, int]:
    """The rescue leg lowered from 20 mm above its stance line onto the carriage in 0.3 s (its
    commands every 4 ms): when the foot touched, its normal force after, and how many times the
    world linearised the foot (forward kinematics)."""
    import benchrig.sim.world as world_module

    monkeypatch.setattr(world_module, "FOOT_CURVATURE_M", curvature_m)
    calls = []
    real_fk = forward_kinematics

    def counted(*args: object, **kwargs: object) -> object:
        calls.append(1)
        return real_fk(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(world_module, "forward_kinematics", counted)
    clock = FakeClock()
    lengths = LinkLengths(A=0.1, B=0.18, C=0.18, D=0.1, E=0.05, N=0.13)
    world = SimWorld(
        lengths, params=WorldParams(scale_sign=DRAG_SIGN), clock=clock, ground=GroundParams()
    )
    start = inverse_kinematics(lengths, 0.12, STANCE_Y + 0.02, "-+")
    world.set_link_angles(float(start.q_a), float(start.q_d))
    world.engage_ground(STANCE_Y + 0.003, Load())
    calls.clear()
    touched = math.nan
    for i in range(1, 100):
        y = STANCE_Y + 0.02 * max(1.0 - i / 75, 0.0)
        pose = inverse_kinematics(lengths, 0.12, y, "-+")
        for joint, q in (("A", pose.q_a), ("D", pose.q_d)):
            motor = world.calibration[joint].motor_position(float(q))
            world.command(joint, MitCommand(motor, 0.0, kp=160.0, kd=1.2))
        clock.t += 0.004
        world.advance()
        if math.isnan(touched) and world.ground is not None and world.ground.contact:
            touched = i * 0.004
    assert world.ground is not None
    return touched, world.ground.normal_n, len(calls)


def test_a_foot_in_the_air_is_linearised_by_its_clearance_and_touches_down_the_same(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    every_2_mrad = _touch_down(monkeypatch, math.inf)  # the linearisation before: every 2 mrad
    by_clearance = _touch_down(monkeypatch, 2.0)
    assert by_clearance[0] == pytest.approx(every_2_mrad[0], abs=0.0041)  # the same cycle
    assert by_clearance[1] == pytest.approx(every_2_mrad[1], rel=1e-3)
    assert by_clearance[2] < 0.5 * every_2_mrad[2]

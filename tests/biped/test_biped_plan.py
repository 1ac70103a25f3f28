"""A rig with legs: its file, the bus budget, the plan of a biped (gait phases, the morph's pose),
and faults named per motor. Nothing here runs the twin."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchrig.errors import BenchrigError, ProtocolError
from benchrig.model import forward_kinematics
from benchrig.plan import FollowPathStep, SetGeometryStep
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.bus_budget import bus_load, frame_bits
from benchrig.protocol.morph_pose import morph_geometries
from benchrig.protocol.planner import make_plan
from benchrig.sim.faults import FaultSpecError, parse_fault

ROOT = Path(__file__).resolve().parents[2]
BIPED_RIG = ROOT / "protocols" / "rigs" / "sim-biped.yaml"
BIPED = ROOT / "protocols" / "biped.yaml"


def _rig_text(tmp_path: Path, old: str, new: str) -> Path:
    text = BIPED_RIG.read_text()
    assert old in text
    path = tmp_path / "rig.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_rig_with_legs_names_each_motor_with_its_leg() -> None:
    rig = load_rig(BIPED_RIG).model
    assert rig.leg_names() == ("left", "right")
    assert list(rig.motors) == ["left.A", "left.D", "right.A", "right.D"]
    assert [m.id for m in rig.motors.values()] == [104, 105, 106, 107]
    assert sorted(rig.link_axes("N")) == ["left.N", "right.N"]


def test_the_one_leg_rig_keeps_its_names() -> None:
    rig = load_rig(None).model
    assert rig.leg_names() == ()
    assert list(rig.motors) == ["A", "D"]


def test_two_motors_of_two_legs_on_one_can_id_are_refused(tmp_path: Path) -> None:
    path = _rig_text(tmp_path, "id: 106", "id: 104")
    with pytest.raises(BenchrigError, match="share CAN id 104"):
        load_rig(path)


def test_an_axis_of_a_leg_the_rig_does_not_have_is_refused(tmp_path: Path) -> None:
    path = _rig_text(tmp_path, "right.N:", "middle.N:")
    with pytest.raises(BenchrigError, match=r"middle\.N"):
        load_rig(path)


def test_frame_lengths_are_the_worst_case_stuffed_can_frames() -> None:
    # 8 data bytes: 131 (extended) and 111 (standard) bits, stuffing of the 118 and 98 bits
    # from SOF to CRC at one bit in four (29 and 24), interframe space included.
    assert frame_bits(extended=True) == 160
    assert frame_bits(extended=False) == 135
    load = bus_load(load_rig(BIPED_RIG).model)
    assert load.frames_per_s == 2000  # 250 Hz
    assert load.capacity_frames_per_s == pytest.approx(6250)
    assert load.utilisation == pytest.approx(0.32)
    assert load.max_rate_hz == 781


def test_a_control_rate_the_bus_cannot_carry_is_refused_with_the_rate_it_can(
    tmp_path: Path,
) -> None:
    path = _rig_text(tmp_path, "control_rate: 250 Hz", "control_rate: 1000 Hz")
    with pytest.raises(ProtocolError) as caught:
        make_plan(load_protocol(BIPED), load_rig(path))
    text = str(caught.value)
    assert "8000 CAN frames/s" in text and "at most 781 Hz" in text
    assert "rig.yaml" in text


def test_the_biped_plan_alternates_the_legs_and_holds_them_through_the_morph() -> None:
    rig = load_rig(BIPED_RIG)
    plan = make_plan(load_protocol(BIPED), rig)
    assert plan.legs == ("left", "right")
    gaits = [s for s in plan.steps if isinstance(s, FollowPathStep)]
    assert [g.params.phases for g in gaits] == [{"left": 0.0, "right": 0.5}] * 2
    assert gaits[1].params.load is not None
    (morph,) = [s for s in plan.steps if isinstance(s, SetGeometryStep) and s.params.hold_link_rad]
    assert morph.configuration == "rescue"
    assert sorted(morph.params.axis_moves_mm) == sorted(
        f"{leg}.{link}" for leg in ("left", "right") for link in "NBC"
    )
    hold = morph.params.hold_link_rad
    assert hold is not None and set(hold) == set(rig.model.motors)
    speeds = {"N": 0.06, "B": 0.05, "C": 0.05}
    search, rescue = (c.lengths for c in plan.configurations)
    for lengths in morph_geometries(search, rescue, speeds):
        state = forward_kinematics(lengths, hold["left.A"], hold["left.D"], "down")
        assert bool(state.usable), lengths
    assert rescue.B == pytest.approx(0.18) and rescue.N == pytest.approx(0.13)


def test_a_one_leg_step_on_a_biped_is_refused(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(
        "protocol: p\nconfigurations: [{name: c}]\nsteps:\n  - pose: {foot: [0.05, -0.2]}\n"
    )
    with pytest.raises(ProtocolError, match="drives one leg"):
        make_plan(load_protocol(protocol), load_rig(BIPED_RIG))


def test_faults_name_a_motor_with_its_leg() -> None:
    fault = parse_fault("motor_silent=right.D@2.0")
    assert (fault.motor, fault.at_s) == ("right.D", 2.0)
    assert parse_fault("weak_motor=left.a:0.7").motor == "left.A"
    with pytest.raises(FaultSpecError):
        parse_fault("motor_silent=right.Q")


def test_the_twin_refuses_a_fault_on_a_motor_it_does_not_have() -> None:
    from benchrig.sim import SimulatedBench

    ids = {"left.A": 1, "left.D": 2, "right.A": 3, "right.D": 4}
    with pytest.raises(BenchrigError, match="no motor D"):
        SimulatedBench(legs=("left", "right"), motor_ids=ids, faults=["motor_silent=D@1"])

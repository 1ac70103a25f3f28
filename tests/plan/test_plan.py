"""The plan as typed data: written to plan.json, read back by the one reader, refused the same
way by the report and the views when it is bad."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from benchrig.errors import LogError
from benchrig.plan import (
    PLAN_ATTACHMENT,
    FollowPathStep,
    PlanUncertainty,
    PoseStep,
    RampCurrentStep,
    read_model_record,
    read_plan,
)
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import Recorder, open_log
from benchrig.report import read_run
from benchrig.viz import RunContext

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures" / "protocols"
PASS_LOG = ROOT / "fixtures" / "logs" / "quick_pull_pass.mcap"


def _plan(path: Path):
    return make_plan(load_protocol(path), load_rig(None))


def test_a_plan_reads_back_as_it_was_written():
    plan = _plan(FIXTURES / "quick_pull.yaml")
    back = read_plan(plan.to_json(), "memory")
    assert back == plan
    assert back.to_json() == plan.to_json()
    assert [type(s) for s in back.steps] == [type(s) for s in plan.steps]
    assert json.loads(plan.to_json())["estimated_duration_s"] == pytest.approx(plan.duration_s)


def test_a_walk_plan_reads_back_with_its_typed_poses():
    plan = _plan(ROOT / "protocols" / "walk.yaml")
    back = read_plan(plan.to_json(), "memory")
    walks = [s for s in back.steps if isinstance(s, FollowPathStep)]
    assert walks
    for step in walks:
        assert step.pose_after() == step.params.start_pose
        assert step.params.start_pose.foot_m == step.params.stance_start_m
    assert back == plan


def test_the_plan_carries_the_rig_model_the_runner_uses():
    rig = load_rig(None)
    plan = _plan(FIXTURES / "one_pull.yaml")
    for name, spec in rig.model.motors.items():
        model = plan.motors[name]
        assert model.torque_constant_nm_per_a == spec.torque_constant
        assert model.calibration.offset_rad == pytest.approx(spec.calibration.offset)
        assert model.calibration.direction == spec.calibration.direction
    record = plan.model_record()
    back = read_model_record(record, plan.protocol, "memory")
    assert back.calibration == plan.calibration
    assert back.scale_sign == plan.scale_sign


def test_a_log_written_before_the_typed_plan_still_reads():
    log = open_log(PASS_LOG)
    raw = json.loads(log.attachments[PLAN_ATTACHMENT].data)
    plan = read_plan(raw, str(PASS_LOG))
    again = plan.to_json_dict()
    for motor in ("A", "D"):  # the old plan wrote the direction as a float
        assert raw["calibration"][motor]["direction"] == again["calibration"][motor]["direction"]
        raw["calibration"][motor]["direction"] = again["calibration"][motor]["direction"]
    # The estimated duration is derived: written under its new name, never read back.
    assert again.pop("estimated_duration_s") == pytest.approx(raw.pop("duration_s"))
    _assert_holds(again, raw)
    poses = [s for s in plan.steps if isinstance(s, PoseStep)]
    assert poses[0].params.pose.mode == "-+"
    # What the old plan did not record reads as a rig without those blocks would plan it.
    assert plan.uncertainty == PlanUncertainty()
    assert plan.supply is None
    assert all(c.criterion == "tolerance" for c in plan.configurations)
    assert poses[0].params.pose.sensitivity_per_mm is None


def _assert_holds(new: object, old: object, where: str = "plan") -> None:
    """Every value of the old plan is in the new one, unchanged (the new one may add keys)."""
    if isinstance(old, dict):
        assert isinstance(new, dict), where
        for key, value in old.items():
            assert key in new, f"{where}.{key} was dropped"
            _assert_holds(new[key], value, f"{where}.{key}")
    elif isinstance(old, list):
        assert isinstance(new, list) and len(new) == len(old), where
        for i, (n, o) in enumerate(zip(new, old, strict=True)):
            _assert_holds(n, o, f"{where}[{i}]")
    else:
        assert new == old, f"{where}: {new!r} != {old!r}"


def _pose_index(data: dict) -> int:
    return next(i for i, s in enumerate(data["steps"]) if s["kind"] == "pose")


def _ramp_index(data: dict) -> int:
    return next(i for i, s in enumerate(data["steps"]) if s["kind"] == "ramp_current")


def _no_foot(data: dict) -> str:
    i = _pose_index(data)
    del data["steps"][i]["params"]["pose"]["foot_m"]
    return f"steps[{i}].params.pose.foot_m: field required"


def _unknown_kind(data: dict) -> str:
    data["steps"][0]["kind"] = "jump"
    return "steps[0]: input tag 'jump' found using 'kind' does not match any of the expected tags"


def _string_current(data: dict) -> str:
    i = _ramp_index(data)
    data["steps"][i]["params"]["motor_current_a"]["A"] = "a lot"
    return f"steps[{i}].params.motor_current_a.A: input should be a valid number"


def _zero_direction(data: dict) -> str:
    data["calibration"]["D"]["direction"] = 0
    return "calibration.D.direction: input should be -1 or 1"


def _negative_kt(data: dict) -> str:
    data["torque_constant_nm_per_a"]["A"] = -0.78
    return "torque_constant_nm_per_a.A: input should be greater than 0"


def _infinite_force(data: dict) -> str:
    i = _ramp_index(data)
    data["steps"][i]["params"]["predicted_fx_n"] = math.inf
    return f"steps[{i}].params.predicted_fx_n: input should be a finite number"


def _missing_motor(data: dict) -> str:
    del data["torque_constant_nm_per_a"]["D"]
    return "every motor needs a torque constant and a calibration"


BREAKS = [_no_foot, _unknown_kind, _string_current, _zero_direction, _negative_kt]
BREAKS += [_infinite_force, _missing_motor]


@pytest.mark.parametrize("breaker", BREAKS, ids=lambda f: f.__name__.strip("_"))
def test_bad_plan_data_names_the_source_and_the_field(breaker):
    data = json.loads(_plan(FIXTURES / "one_pull.yaml").to_json())
    expected = breaker(data)
    with pytest.raises(LogError) as caught:
        read_plan(data, "run.mcap")
    message = str(caught.value)
    assert message.startswith("run.mcap: plan.json is not a benchrig plan: ")
    assert expected in message


def _log_with_plan(path: Path, plan_json: bytes) -> Path:
    """A copy of the passing fixture log with another plan.json."""
    source = open_log(PASS_LOG)
    attachments = [
        (name, "application/json" if name.endswith(".json") else "application/yaml", a.data)
        for name, a in source.attachments.items()
        if name != PLAN_ATTACHMENT
    ]
    recorder = Recorder(path)
    recorder.start(
        {name: dict(record) for name, record in source.metadata.items()},
        [*attachments, (PLAN_ATTACHMENT, "application/json", plan_json)],
        protocol="quick_pull",
        rig="simulated-bench",
        simulated=True,
    )
    recorder.close("completed", "all steps done", None, 0)
    return path


def test_bad_plan_data_is_one_error_in_the_report_and_the_views(tmp_path, run_cli):
    data = json.loads(open_log(PASS_LOG).attachments[PLAN_ATTACHMENT].data)
    bad = copy.deepcopy(data)
    expected = _no_foot(bad)
    path = _log_with_plan(tmp_path / "bad-plan.mcap", json.dumps(bad).encode())
    with pytest.raises(LogError) as by_report:
        read_run(path)
    with pytest.raises(LogError) as by_views:
        RunContext.from_log(open_log(path))
    assert str(by_report.value) == str(by_views.value)
    assert expected in str(by_report.value) and str(path) in str(by_report.value)
    result = run_cli("report", str(path), "--out", str(tmp_path / "report"))
    assert result.exit_code == 2
    assert expected in result.stderr


def test_the_views_and_the_report_see_the_same_plan(tmp_path):
    data = open_log(PASS_LOG).attachments[PLAN_ATTACHMENT].data
    path = _log_with_plan(tmp_path / "same.mcap", data)
    plan = read_run(path).plan
    context = RunContext.from_log(open_log(path))
    assert context == RunContext.from_plan(plan)
    assert context.calibration == plan.calibration
    ramps = [s for s in plan.steps if isinstance(s, RampCurrentStep)]
    assert ramps and all(s.params.duration_s > 0 for s in ramps)

"""The rig's uncertainty, sensitivity and supply statements, the stance's direction and
clearance, and what the plan (and `validate --json`) records of them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from benchrig.errors import ProtocolError, RigError
from benchrig.plan import (
    PlanSupply,
    PlanUncertainty,
    PoseStep,
    RampCurrentStep,
    planned_poses,
    sensitivity_warnings,
)
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan

ROOT = Path(__file__).resolve().parents[2]
SIM_RIG = ROOT / "src/benchrig/data/sim-rig.yaml"
FIXTURES = ROOT / "fixtures" / "protocols"

PROTOCOL = """\
protocol: stances
configurations:
  - name: rescue
    preset: retracted-BC
{expect}
steps:
  - set_geometry: {{}}
  - pose:
      stance_start: {{stride: 80 mm, kappa_max: 6, resolution: 2 mm, {stance}}}
  - repeat:
      times: 1
      steps:
        - clamp: {{}}
        - ramp_current: {{to: 1 A, duration: 0.2 s}}
        - sample_scale: {{samples: 1}}
        - ramp_current: {{to: 0 A, duration: 0.1 s}}
        - release: {{}}
expectations:
  default: {default}
"""


def _protocol(tmp_path: Path, stance: str = "", default: str = "{}", expect: str = "") -> Path:
    path = tmp_path / "protocol.yaml"
    path.write_text(PROTOCOL.format(stance=stance, default=default, expect=expect))
    return path


def _rig(tmp_path: Path, old: str, new: str) -> Path:
    text = SIM_RIG.read_text()
    assert old in text
    path = tmp_path / "rig.yaml"
    path.write_text(text.replace(old, new))
    return path


def _pose(plan) -> PoseStep:
    return next(s for s in plan.steps if isinstance(s, PoseStep))


def _ramp(plan) -> RampCurrentStep:
    return next(
        s for s in plan.steps if isinstance(s, RampCurrentStep) and s.params.predicted_scale_n
    )


# -- the rig's uncertainty block ---------------------------------------------------------------


def test_a_rig_without_the_block_plans_with_the_issue_defaults(tmp_path):
    text = SIM_RIG.read_text()
    path = tmp_path / "rig.yaml"
    path.write_text(text[: text.index("uncertainty:\n")])
    rig = load_rig(path)
    assert "uncertainty:" not in rig.source.raw.decode()
    budget = rig.model.uncertainty.plan_model(rig.model.scale.resolution)
    assert budget.link_length_m == dict.fromkeys("ABCDEN", 0.001)
    assert budget.offset_rad == dict.fromkeys("AD", pytest.approx(math.radians(0.5)))
    assert budget.torque_constant_rel == {"A": 0.05, "D": 0.05}
    assert budget.torque_constant_common is True
    assert budget.friction_nm == budget.friction_u_nm == {"A": 0.0, "D": 0.0}
    assert budget.scale_display_step_n == pytest.approx(0.1 * 9.80665)
    assert (budget.method, budget.k) == ("linear", 2.0)
    assert budget == PlanUncertainty(offset_rad=budget.offset_rad)
    # The paper's testbed states the same defaults explicitly.
    paper = load_rig(ROOT / "protocols/rigs/paper-testbed.yaml").model
    assert paper.uncertainty.plan_model(paper.scale.resolution) == budget


def test_per_item_entries_override_only_their_items(tmp_path):
    block = (
        "uncertainty:\n  method: monte-carlo\n  link_length: {C: 2 mm}\n"
        "  calibration_offset: {D: 1 deg}\n  torque_constant: {A: 3 %}\n"
        "  friction: {A: {value: 0.03 N·m, u: 0.01 N·m}}\n"
        "  scale: {noise: 0.3 N, accuracy: 0.2 kg}\n"
    )
    old = SIM_RIG.read_text()
    start = old.index("uncertainty:\n")
    path = tmp_path / "rig.yaml"
    path.write_text(old[:start] + block)
    plan = make_plan(load_protocol(_protocol(tmp_path)), load_rig(path))
    u = plan.uncertainty
    assert u.method == "monte-carlo"
    assert u.link_length_m["C"] == pytest.approx(0.002) and u.link_length_m["B"] == 0.001
    assert u.offset_rad == {
        "A": pytest.approx(math.radians(0.5)),
        "D": pytest.approx(math.radians(1)),
    }
    # One motor's torque constant given: the two are independent; the other keeps 5 %.
    assert (u.torque_constant_rel, u.torque_constant_common) == ({"A": 0.03, "D": 0.05}, False)
    assert (u.friction_nm, u.friction_u_nm) == ({"A": 0.03, "D": 0.0}, {"A": 0.01, "D": 0.0})
    assert u.scale_accuracy_n == pytest.approx(0.2 * 9.80665)
    # The plan's ramp carries the uncertainty of its prediction from this budget.
    u_p = _ramp(plan).params.predicted_scale_u_n
    assert u_p is not None
    assert u_p > 0.0


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("link_length: 1 mm", "link_length: {X: 1 mm}", "unknown link 'X'; links are A, B, C"),
        ("calibration_offset: 0.5 deg", "calibration_offset: -1 deg", "uncertainty is >= 0"),
        ("method: linear", "method: bayes", "input should be 'linear' or 'monte-carlo'"),
        ("torque_constant: 5 %", "torque_constant: 5 mm", "'5 mm' is a length, expected a ratio"),
        ("noise: 0.3 N,", "noyse: 0.3 N,", "unknown key 'noyse' (did you mean 'noise'?)"),
        ("current_limit: 1 A", "current_limit: 1 V", "'1 V' is a voltage, expected a current"),
    ],
)
def test_a_bad_entry_names_the_rig_file_line_and_field(tmp_path, old, new, message):
    path = _rig(tmp_path, old, new)
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if new in text)
    with pytest.raises(RigError) as caught:
        load_rig(path)
    assert message in str(caught.value)
    assert f"{path}:{line}:" in str(caught.value)


def test_the_supply_and_its_stall_power_balance():
    rig = load_rig(None).model
    assert rig.supply is not None
    supply = rig.supply.plan_model()
    assert supply == PlanSupply(
        voltage_v=24.0, current_limit_a=1.0, phase_resistance_ohm=0.3, quiescent_w=2.4
    )
    # 1 A in both motors at stall: 2 x 3/2 x 0.3 x 1 + 2 x 2.4 = 5.7 W, 0.2375 A at 24 V.
    assert supply.stall_current_a({"A": 1.0, "D": -1.0}) == pytest.approx(5.7 / 24.0)
    # The most both can hold: 2 x 3/2 x 0.3 x I² = 24 - 4.8 W.
    assert supply.largest_stall_current_a() == pytest.approx(math.sqrt(19.2 / 0.9))


# -- the stance: direction, clearance, and both ends in the plan -------------------------------


def test_direction_names_the_end_where_the_stance_starts(tmp_path):
    rig = load_rig(None)
    plans = {
        end: make_plan(load_protocol(_protocol(tmp_path, f"direction: {end}")), rig)
        for end in ("-x", "+x")
    }
    minus, plus = (_pose(plans[e]).params.pose for e in ("-x", "+x"))
    assert minus.stance is not None and plus.stance is not None
    assert minus.stance.direction == "-x" and minus.stance.x_start_m < minus.stance.x_end_m
    assert plus.stance.direction == "+x" and plus.stance.x_start_m > plus.stance.x_end_m
    # The same stance from its two ends: each records the other.
    assert minus.foot_m == pytest.approx(plus.stance.end_foot_m)
    assert minus.stance.start_max_fx_per_nm == pytest.approx(plus.stance.end_max_fx_per_nm)
    # Without a direction the stance starts at +x.
    default = load_protocol(_protocol(tmp_path)).model.steps[1]
    assert default.kind == "pose" and default.stance_start is not None
    assert default.stance_start.direction == "+x"


@pytest.mark.parametrize(("number", "meant"), [("-1", "+x"), ("1", "-x")])
def test_the_old_numeric_direction_is_refused_with_what_it_meant(tmp_path, number, meant):
    path = _protocol(tmp_path, f"direction: {number}")
    with pytest.raises(ProtocolError) as caught:
        load_protocol(path)
    text = str(caught.value)
    line = next(i for i, t in enumerate(path.read_text().splitlines(), 1) if "direction" in t)
    assert f"{path}:{line}:" in text and "steps[1].pose.stance_start.direction" in text
    assert f"write '{meant}'" in text


def test_clearance_keeps_a_swing_above_the_stance_and_is_recorded(tmp_path):
    rig = load_rig(None)
    low = make_plan(load_protocol(_protocol(tmp_path, "clearance: 0 mm")), rig)
    high = make_plan(load_protocol(_protocol(tmp_path, "clearance: 30 mm")), rig)
    low_pose, high_pose = _pose(low).params.pose, _pose(high).params.pose
    assert high_pose.stance is not None and high_pose.stance.clearance_m == pytest.approx(0.03)
    assert high_pose.stance.refined and high_pose.stance.kappa_max == 6.0
    assert high_pose.foot_m[1] < low_pose.foot_m[1]  # the swing band pushes the stance down


def test_the_plan_records_both_ends_and_their_predictions(tmp_path):
    plan = make_plan(load_protocol(_protocol(tmp_path, "direction: +x")), load_rig(None))
    pose, ramp = _pose(plan).params.pose, _ramp(plan)
    stance, other = pose.stance, ramp.params.other_end
    assert stance is not None and other is not None
    assert other.foot_m == pytest.approx(stance.end_foot_m)
    assert other.current_a is not None
    # Each end pulls with its own torque signs, the ramp's current magnitudes.
    assert {abs(v) for v in other.current_a.values()} == {1.0}
    kt = plan.torque_constant_nm_per_a["A"]
    for prediction, fx_per_nm in (
        (ramp.params.predicted_scale_n, stance.start_max_fx_per_nm),
        (other.predicted_scale_n, stance.end_max_fx_per_nm),
    ):
        # k_t x 1 A less the stated friction, times the end's max F_x per N·m.
        friction = plan.uncertainty.friction_nm["A"]
        assert fx_per_nm is not None
        assert prediction == pytest.approx((kt - friction) * fx_per_nm, rel=1e-6)
    assert pose.sensitivity_per_mm == pytest.approx(stance.start_sensitivity_per_mm, rel=1e-6)


# -- expectations: the criterion -----------------------------------------------------------------


FOOT_PROTOCOL = """\
protocol: criteria
configurations:
  - name: inherits
    preset: baseline
  - name: own
    preset: baseline
    expect: {{abs: 5 N}}
  - name: tolerance
    preset: baseline
    expect: {{criterion: tolerance}}
steps:
  - pose: {{foot: [48 mm, -142 mm]}}
expectations:
  default: {default}
"""


@pytest.mark.parametrize(
    ("default", "criteria"),
    [
        ("{}", ["tolerance", "tolerance", "tolerance"]),
        # An expect without a criterion takes the default's.
        ("{criterion: en}", ["en", "en", "tolerance"]),
    ],
)
def test_the_criterion_and_its_inheritance(tmp_path, default, criteria):
    path = tmp_path / "criteria.yaml"
    path.write_text(FOOT_PROTOCOL.format(default=default))
    rig = _rig(tmp_path, "prediction_sensitivity_max: 5 %", "prediction_sensitivity_max: 7 %")
    plan = make_plan(load_protocol(path), load_rig(rig))
    assert [c.criterion for c in plan.configurations] == criteria
    assert plan.configurations[1].tolerance_abs_n == 5.0
    # The rig's limits reach the plan too.
    assert plan.prediction_sensitivity_max_per_mm == pytest.approx(0.07)


def test_pull_force_states_its_conventions():
    protocol = load_protocol(ROOT / "protocols" / "pull_force.yaml").model
    pose = protocol.steps[1]
    assert pose.kind == "pose" and pose.stance_start is not None
    target = pose.stance_start
    assert (target.direction, target.clearance, target.kappa_max, target.resolution) == (
        "+x",
        pytest.approx(0.03),
        6.0,
        pytest.approx(0.001),
    )
    assert protocol.expectations.default.criterion == "en"


# -- sensitivity and validate --json -------------------------------------------------------------


@pytest.fixture(scope="module")
def pull_en_plan():
    return make_plan(load_protocol(FIXTURES / "pull_en.yaml"), load_rig(None))


def test_sensitivity_warnings_follow_the_rig_limit(pull_en_plan):
    (pose,) = planned_poses(pull_en_plan)
    assert pose.sensitivity_per_mm is not None and pose.sensitivity_per_mm > 0.05
    (warning,) = sensitivity_warnings(pull_en_plan)
    assert f"{pose.sensitivity_per_mm * 100:.1f} %" in warning and "5 %" in warning
    lax = pull_en_plan.model_copy(
        update={"prediction_sensitivity_max_per_mm": pose.sensitivity_per_mm + 0.01}
    )
    assert sensitivity_warnings(lax) == []


def test_validate_json_prints_the_plan_with_every_pose_prediction(run_cli):
    result = run_cli("validate", str(FIXTURES / "pull_en.yaml"), "--json")
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    steps = data["steps"]
    assert data["estimated_duration_s"] == pytest.approx(sum(s["duration_s"] for s in steps))
    assert "duration_s" not in data
    assert [p["configuration"] for p in data["poses"]] == ["baseline"]
    for pose in data["poses"]:
        assert pose["predicted_scale_n"] > 0 and pose["prediction_u_n"] > 0
        assert pose["sensitivity_per_mm"] > 0
        assert pose["stance"]["direction"] == "+x"
        assert pose["other_end"]["foot_m"] == [pose["stance"]["x_end_m"], pose["stance"]["y_m"]]
        ramp = next(
            s
            for s in steps
            if s["kind"] == "ramp_current"
            and s["configuration"] == pose["configuration"]
            and s["params"]["predicted_scale_n"] > 0
        )
        assert ramp["params"]["predicted_scale_u_n"] == pose["prediction_u_n"]
    assert any("baseline" in w for w in data["warnings"])
    # Beside the poses and the warnings it is plan.json: it reads back as the plan.
    from benchrig.plan import read_plan

    plan = read_plan({k: v for k, v in data.items() if k not in ("poses", "warnings")}, "stdout")
    assert plan.duration_s == pytest.approx(data["estimated_duration_s"])

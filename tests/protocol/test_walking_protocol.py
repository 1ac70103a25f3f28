"""Walking in the protocol language: expectations (a default and each configuration's own), the
load a walk drags, the stance for dragging; what the plan carries of them, and bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchrig.errors import ProtocolError
from benchrig.plan import FollowPathStep, read_plan
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan

ROOT = Path(__file__).resolve().parents[2]
FIVE_LB_N = 5 * 0.45359237 * 9.80665

BASE = """\
protocol: walking
configurations:
  - name: rescue
    lengths: {{B: 18 cm, C: 18 cm, N: 13 cm}}
{own}
steps:
  - set_geometry: {{}}
  - follow_path:
      stance: {{stride: 60 mm, kappa_max: 6, resolution: 2 mm{friction}}}
      swing_height: 20 mm
      cycles: 1
{load}
expectations:
  walking:
    tracking: {{rms: 3 mm, max: 8 mm}}
    work_alignment: {{min: 80 %}}
    drag_force: {{min: 5 lb}}
"""


def plan_of(tmp_path: Path, own: str = "", load: str = "", friction: str = ""):
    path = tmp_path / "walking.yaml"
    path.write_text(BASE.format(own=own, load=load, friction=friction), encoding="utf-8")
    return make_plan(load_protocol(path), load_rig(None)), path


def test_walking_expectations_reach_the_plan_in_si_units(tmp_path):
    plan, _ = plan_of(tmp_path)
    limits = plan.configurations[0].walking
    assert limits is not None
    assert limits.tracking_rms_m == pytest.approx(0.003)
    assert limits.tracking_max_m == pytest.approx(0.008)
    assert limits.alignment_min == pytest.approx(0.8)
    assert limits.drag_force_min_n == pytest.approx(FIVE_LB_N)  # 5 lb on the scale: 22.24 N
    assert limits.no_slip_mu is None and limits.flatness_rms_m_s is None


def test_a_configurations_own_expectations_replace_the_defaults_check_by_check(tmp_path):
    own = "    expect_walking: {tracking: {rms: 1 mm}, no_slip: {mu: 0.9}}"
    plan, _ = plan_of(tmp_path, own=own)
    limits = plan.configurations[0].walking
    assert limits is not None
    assert limits.tracking_rms_m == pytest.approx(0.001)
    assert limits.tracking_max_m is None  # the whole tracking entry is the configuration's
    assert limits.no_slip_mu == pytest.approx(0.9)
    assert limits.alignment_min == pytest.approx(0.8)  # still the default's


def test_a_walk_with_a_load_asks_the_operator_and_plans_the_drag_stance(tmp_path):
    load = "      load: {mass: 5 lb, static_friction: 1.2, kinetic_friction: 1.1}"
    free, _ = plan_of(tmp_path, load=load)
    drag, _ = plan_of(tmp_path, load=load, friction=", friction: 0.8")
    (walk,) = [s for s in drag.steps if isinstance(s, FollowPathStep)]
    (free_walk,) = [s for s in free.steps if isinstance(s, FollowPathStep)]
    params = walk.params
    assert params.load is not None
    assert params.load.mass_kg == pytest.approx(5 * 0.45359237)
    assert (params.load.static_friction, params.load.kinetic_friction) == (1.2, 1.1)
    assert "lower it onto the rail's carriage" in params.load.setup_prompt
    assert "hook the 2.27 kg load" in params.load.setup_prompt
    assert "dragging 2.27 kg" in walk.label
    assert params.stance_start_m != free_walk.params.stance_start_m  # criterion 2 moves it
    again = read_plan(drag.to_json(), "plan.json")
    assert again == drag


def test_a_plan_without_walks_writes_no_walking_fields(tmp_path):
    plan = make_plan(
        load_protocol(ROOT / "fixtures" / "protocols" / "one_pull.yaml"), load_rig(None)
    )
    data = plan.to_json_dict()
    assert "walking" not in data["configurations"][0]


@pytest.mark.parametrize(
    ("own", "load", "message"),
    [
        ("    expect_walking: {tracking: {}}", "", "give rms, max or both"),
        ("    expect_walking: {trackin: {rms: 1 mm}}", "", "did you mean 'tracking'"),
        ("    expect_walking: {drag_force: {min: 5 parsecs}}", "", "unknown unit 'parsecs'"),
        (
            "",
            "      load: {mass: 5 lb, static_friction: 0.5, kinetic_friction: 0.6}",
            "kinetic_friction 0.6 is above static_friction 0.5",
        ),
    ],
    ids=["tracking-without-limits", "typo", "unit", "load-friction"],
)
def test_bad_walking_input_names_the_file_line_and_field(tmp_path, own, load, message):
    with pytest.raises(ProtocolError) as caught:
        plan_of(tmp_path, own=own, load=load)
    text = str(caught.value)
    assert message in text
    assert f"{tmp_path / 'walking.yaml'}:" in text


def test_a_drag_against_the_scale_is_refused_before_anything_moves(tmp_path):
    path = tmp_path / "walking.yaml"
    # direction -x: the stance starts at its -x end and sweeps towards +x, against the scale.
    text = BASE.format(own="", load="      load: {mass: 1 kg}", friction=", direction: -x")
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ProtocolError) as caught:
        make_plan(load_protocol(path), load_rig(None))
    assert "follow_path.stance.direction: a walk dragging a load" in str(caught.value)
    assert "starting at its +x end (direction: +x)" in str(caught.value)
    assert f"{path}:8:" in str(caught.value)  # the step


@pytest.mark.parametrize("name", ["walk.yaml", "drag.yaml"])
def test_the_shipped_walking_protocols_plan_on_the_simulated_rig(name):
    plan = make_plan(load_protocol(ROOT / "protocols" / name), load_rig(None))
    assert all(c.walking is not None for c in plan.configurations)
    if name == "drag.yaml":
        (config,) = plan.configurations
        assert config.lengths.B == config.lengths.C == pytest.approx(0.18)
        assert config.lengths.N == pytest.approx(0.13)
        (walk,) = [s for s in plan.steps if isinstance(s, FollowPathStep)]
        assert walk.params.cycles >= 5
        assert walk.params.load is not None
        assert walk.params.load.mass_kg == pytest.approx(5 * 0.45359237)
        assert config.walking is not None
        assert config.walking.drag_force_min_n == pytest.approx(FIVE_LB_N)
        assert config.walking.no_slip_mu is not None
        assert plan.duration_s < 60.0  # under a minute on the twin

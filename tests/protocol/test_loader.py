"""Protocol and rig files: every bad file gives one clear message with file:line:column."""

from pathlib import Path

import pytest

from benchrig.errors import ProtocolError, RigError
from benchrig.plan import RampCurrentStep
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan

BAD = Path(__file__).parent / "bad"
ROOT = Path(__file__).resolve().parents[2]

# file, the line the message must point at, and text it must contain
CASES = [
    ("yaml_syntax.yaml", 6, "YAML syntax error"),
    ("unknown_step.yaml", 6, "unknown step 'hodl' (did you mean 'hold'?)"),
    ("unknown_key.yaml", 6, "unknown key 'durration' (did you mean 'duration'?)"),
    ("wrong_type.yaml", 7, "steps[1].repeat.times: input should be a valid integer"),
    (
        "negative_duration.yaml",
        6,
        "steps[1].wait.duration: input should be greater than 0, got -2.0",
    ),
    ("unknown_unit.yaml", 6, "unknown unit 'fortnights' in '3 fortnights'; time units are"),
    ("current_above_limit.yaml", 8, "9 A for motor A is above the rig's current limit 4 A"),
    ("unreachable_pose.yaml", 6, "loop D-C-E cannot close"),
    ("near_singular_pose.yaml", 6, "condition number 18.8 above the rig's ceiling 10"),
    ("unknown_preset.yaml", 4, "unknown preset 'elongate-N' (did you mean 'elongated-N'?)"),
    ("ramp_unclamped.yaml", 7, "the foot is not clamped"),
    ("not_a_mapping.yaml", 1, "a protocol file is a mapping of keys, got list"),
    ("python_tag.yaml", 1, "unsupported YAML tag"),
]


def _plan(path: Path):
    return make_plan(load_protocol(path), load_rig(None))


@pytest.mark.parametrize(("name", "line", "text"), CASES, ids=[c[0] for c in CASES])
def test_bad_protocol_names_file_line_and_field(name, line, text):
    path = BAD / name
    with pytest.raises(ProtocolError) as caught:
        _plan(path)
    message = str(caught.value)
    assert text in message
    assert f"{path}:{line}:" in message


@pytest.mark.parametrize(("name", "line", "text"), CASES, ids=[c[0] for c in CASES])
def test_bad_protocol_exits_2_with_one_message(run_cli, name, line, text):
    result = run_cli("validate", str(BAD / name))
    assert result.exit_code == 2
    assert result.stderr.startswith("error: ")
    assert text in result.stderr
    assert "Traceback" not in result.stderr


def test_missing_file_is_exit_2(run_cli, tmp_path):
    result = run_cli("validate", str(tmp_path / "nope.yaml"))
    assert result.exit_code == 2
    assert "nope.yaml: file not found" in result.stderr


def test_every_problem_is_reported_at_once(tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text(
        "protocol: many\n"
        "configurations:\n"
        "  - name: base\n"
        "    preset: baselin\n"
        "steps:\n"
        "  - hold: {duration: -1 s}\n"
        "  - wait: {duration: 1 parsec}\n"
        "  - sample_scale: {samples: 0}\n"
    )
    with pytest.raises(ProtocolError) as caught:
        load_protocol(path)
    problems = caught.value.problems
    assert len(problems) == 4
    assert [p.split(":")[1] for p in problems] == ["4", "6", "7", "8"]


def test_shipped_protocols_plan_on_the_simulated_rig():
    for name in ("pull_force.yaml", "walk.yaml"):
        plan = _plan(ROOT / "protocols" / name)
        assert plan.steps
        assert plan.simulated


def test_pull_force_plan_matches_the_paper_experiment():
    plan = _plan(ROOT / "protocols" / "pull_force.yaml")
    assert [c.name for c in plan.configurations] == ["baseline", "retracted-BC", "elongated-N"]
    ramps = [
        s for s in plan.steps if isinstance(s, RampCurrentStep) and any(s.params.current_a.values())
    ]
    assert len(ramps) == 15  # three configurations x five repeats
    assert {abs(v) for s in ramps for v in s.params.current_a.values()} == {1.0}
    samples = [s for s in plan.steps if s.kind == "sample_scale"]
    assert sorted({s.repeat for s in samples}) == [0, 1, 2, 3, 4]
    # The ramp direction tensions the cable: the predicted scale force is positive.
    assert all(s.params.predicted_scale_n > 10.0 for s in ramps)
    assert plan.duration_s < 60.0


def test_alias_bomb_is_refused(tmp_path):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [
        f"a{i}: &a{i} [*a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}, "
        f"*a{i - 1}, *a{i - 1}, *a{i - 1}, *a{i - 1}]"
        for i in range(1, 8)
    ]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ProtocolError, match="document too large"):
        load_protocol(path)


def test_bad_rig_file_names_the_field(tmp_path):
    rig = (ROOT / "src/benchrig/data/sim-rig.yaml").read_text().replace("id: 105", "id: 104")
    path = tmp_path / "rig.yaml"
    path.write_text(rig)
    with pytest.raises(RigError, match="motors A and D share CAN id 104"):
        load_rig(path)

"""The runner takes the torque constants and calibration from the plan it runs; the twin models
each motor's own torque constant; the report judges with the same plan."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from benchrig.devices import ranges_for
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.report import Verdict, report_for_run
from benchrig.runner import RunOptions, run_plan
from benchrig.runner.bench import as_operator
from benchrig.runner.operator import Answer, Prompt
from benchrig.runner.rigs import sim_scale_params

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"
QUANTUM_NM = 2 * ranges_for("AK60-6", "mit-v3").t_max_nm / 4095


def _run(tmp_path: Path, plan, protocol, rig):
    seen = {}
    result = run_plan(
        plan,
        protocol,
        rig,
        lambda text, action: "yes",
        RunOptions(out_dir=tmp_path, on_session=lambda s: seen.setdefault("sim", s.sim)),
    )
    assert result.outcome == "completed", result.reason
    return result, seen["sim"]


def _peak_torque_nm(twin) -> float:
    commands = [f for f in twin.received if f.kind == "command"]
    return float(np.abs([f.fields["torque_nm"] for f in commands]).max())


def test_the_ramp_commands_the_plans_torque_constant_not_the_rig_files(tmp_path):
    protocol, rig = load_protocol(FIXTURES / "one_pull.yaml"), load_rig(None)
    planned = make_plan(protocol, rig)
    assert planned.torque_constant_nm_per_a == {"A": 0.78, "D": 0.78}
    plan = planned.model_copy(update={"torque_constant_nm_per_a": {"A": 0.6, "D": 0.6}})
    result, sim = _run(tmp_path, plan, protocol, rig)
    for twin in sim.twins.values():
        assert _peak_torque_nm(twin) == pytest.approx(0.6 * 1.0, abs=2 * QUANTUM_NM)
    # The live prediction used the plan's k_t: tau = direction * I * 0.6 at every sample.
    predictions = result_log_table(result, "/model/prediction")
    states = result_log_table(result, "/motor/A/state")
    currents = np.interp(
        predictions["log_time_ns"], states["log_time_ns"], states["current_a"].astype(float)
    )
    np.testing.assert_allclose(predictions["tau_a_nm"], currents * 0.6, atol=0.02)
    # The report judges with the plan's k_t too. The motors' own is 0.78: they turned 0.6 N·m
    # into 0.6 / 0.78 A and delivered 0.6 N·m, so the prediction from the reported currents
    # (I x 0.6) falls short by about 0.6 / 0.78, and a wrong k_t in the plan fails the report.
    report = report_for_run(result.log_path, tmp_path / "report")
    (run,) = report.report.runs
    config = run.configurations[0]
    assert config.verdict is Verdict.FAIL, config.finding
    assert config.relative_error is not None and 0.1 < config.relative_error < 0.35


def test_motors_with_their_own_torque_constants_run_on_the_twin_and_pass(tmp_path):
    text = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()
    marker = "    id: 105\n    protocol: mit-v3\n    torque_constant: 0.78 N·m/A"
    assert marker in text
    rig_path = tmp_path / "two-kt-rig.yaml"
    # The indicator settles at once: one_pull's 0.2 s hold is shorter than the shipped scale's
    # 0.3 s settling, which would read a few per cent low (that is the scale, not k_t).
    two_kt = text.replace(marker, marker.replace("0.78 N·m/A", "0.9 N·m/A"))
    rig_path.write_text(two_kt.rstrip("\n") + "\n  scale: {settle_time_constant_s: 0.0}\n")
    protocol, rig = load_protocol(FIXTURES / "one_pull.yaml"), load_rig(rig_path)
    assert sim_scale_params(rig.model).settle_time_constant_s == 0.0
    plan = make_plan(protocol, rig)
    assert plan.torque_constant_nm_per_a == {"A": 0.78, "D": 0.9}
    result, sim = _run(tmp_path, plan, protocol, rig)
    assert sim.world.joints["D"].torque_constant_nm_per_a == 0.9
    assert _peak_torque_nm(sim.twins["A"]) == pytest.approx(0.78, abs=2 * QUANTUM_NM)
    assert _peak_torque_nm(sim.twins["D"]) == pytest.approx(0.9, abs=2 * QUANTUM_NM)
    # D's firmware turns 0.9 N·m into 1 A with its own k_t (with 0.78 it would report 1.15 A).
    states = result_log_table(result, "/motor/D/state")
    assert float(np.abs(states["current_a"].astype(float)).max()) == pytest.approx(1.0, abs=0.05)
    report = report_for_run(result.log_path, tmp_path / "report")
    (run,) = report.report.runs
    config = run.configurations[0]
    assert config.verdict is Verdict.PASS, config.finding
    assert config.cross_check.agrees is True


def result_log_table(result, topic: str):
    from benchrig.record import open_log

    return open_log(result.log_path).table(topic)


def test_a_plain_ask_function_is_answered_by_the_operator():
    def ask(text: str, action: str | None) -> str:
        return f"{text}/{action}"

    operator = as_operator(ask)
    answer = operator.ask(Prompt("clamp?", "clamp"))
    assert (answer.text, answer.by) == ("clamp?/clamp", "operator")

    class Yes:
        def ask(self, prompt: Prompt) -> Answer:
            return Answer("yes", "--yes")

    yes = Yes()
    assert as_operator(yes) is yes


def test_the_twins_torque_constants_are_the_rig_files_unless_its_sim_section_sets_one(tmp_path):
    from benchrig.runner.rigs import sim_torque_constants, sim_world_params

    assert sim_torque_constants(load_rig(None).model) == {"A": 0.78, "D": 0.78}
    text = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()
    assert text.rstrip().endswith("damping_nm_s_per_rad: 0.05")
    rig_path = tmp_path / "sim-kt-rig.yaml"
    rig_path.write_text(text.rstrip() + "\n  torque_constant_nm_per_a: 0.7\n")
    rig = load_rig(rig_path).model
    assert sim_torque_constants(rig) is None
    assert sim_world_params(rig).torque_constant_nm_per_a == 0.7

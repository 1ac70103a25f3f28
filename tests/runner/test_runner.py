"""The runner on the simulated rig: step order on the bus, repeats, prompts, safe ends."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchrig.devices import ZERO_COMMAND, V3MitCodec, ranges_for

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"


def test_a_run_executes_every_step_in_plan_order(quick_pull_run):
    run = quick_pull_run
    assert run.result.outcome == "completed", run.result.reason
    assert run.result.exit_code == 0
    steps = run.log.table("/protocol/step")
    starts = steps[steps["event"] == "start"]
    ends = steps[steps["event"] == "end"]
    assert list(starts["index"]) == list(range(len(run.plan.steps)))
    assert list(ends["index"]) == list(range(len(run.plan.steps)))
    assert ends["ok"].all()
    assert list(starts["kind"]) == [s.kind for s in run.plan.steps]
    # Two configurations, two repeats each.
    samples = starts[starts["kind"] == "sample_scale"]
    assert list(zip(samples["configuration"], samples["repeat"], strict=True)) == [
        ("baseline", 0),
        ("baseline", 1),
        ("elongated-N", 0),
        ("elongated-N", 1),
    ]


def test_prompts_are_answered_by_the_simulated_operator_and_logged(quick_pull_run):
    run = quick_pull_run
    prompts = run.log.table("/protocol/prompt")
    assert list(prompts["action"]) == ["clamp", "release"] * 4
    assert set(prompts["answered_by"]) == {"simulated-operator"}
    assert prompts["answer"].str.startswith(("clamped", "released")).all()
    transcript = [asked for asked, _ in run.sim.operator.transcript]
    assert transcript == ["clamp", "release"] * 4


def test_the_bus_carried_ramps_to_one_amp_and_ended_with_zero_torque(quick_pull_run):
    run = quick_pull_run
    assert run.result.outcome == "completed", run.result.reason
    kt = run.plan.torque_constant_nm_per_a["A"]
    for joint, twin in run.sim.twins.items():
        commands = [f for f in twin.received if f.kind == "command"]
        torques = np.array([f.fields["torque_nm"] for f in commands])
        # The ramp reached the torque of 1 A (within one quantum of the 12-bit field) ...
        quantum = 2 * ranges_for("AK60-6", "mit-v3").t_max_nm / 4095
        assert np.abs(torques).max() == pytest.approx(kt * 1.0, abs=2 * quantum)
        # ... and the last frame the motor received is the zero-torque "off" frame.
        last = twin.received[-1]
        assert last.fields["kp"] == 0 and last.fields["kd"] == 0
        assert abs(last.fields["torque_nm"]) <= quantum, joint
        assert last.data_hex == V3MitCodec().encode_command(twin.motor_id, ZERO_COMMAND).data.hex()


def test_every_frame_on_the_twin_bus_is_in_the_log(quick_pull_run):
    run = quick_pull_run
    tx = run.log.table("/can/tx")
    rx = run.log.table("/can/rx")
    assert run.sim.node.frames_seen == len(tx)
    assert sum(t.counters.replies for t in run.sim.twins.values()) == len(rx)
    assert (tx["is_extended_id"]).all()  # V3 frames are 29-bit
    assert set(tx["arbitration_id"] & 0xFF) == {104, 105}


def test_attachments_are_the_files_byte_for_byte(quick_pull_run):
    from importlib import resources

    run = quick_pull_run
    assert run.log.attachments["protocol.yaml"].data == (FIXTURES / "quick_pull.yaml").read_bytes()
    rig_bytes = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_bytes()
    assert run.log.attachments["rig.yaml"].data == rig_bytes
    assert run.log.metadata["benchrig"]["simulated"] == "true"


def test_a_motor_that_goes_silent_aborts_safely(run_on_twin):
    run = run_on_twin("one_pull.yaml", faults=["motor_silent=A@1.0"])
    assert run.result.outcome == "aborted"
    assert run.result.exit_code == 3
    assert "motor A (CAN ID 104, mit-v3) stopped answering" in run.result.reason
    lifecycle = run.log.table("/run/lifecycle")
    ended = lifecycle[lifecycle["event"] == "ended"].iloc[0]
    assert ended["outcome"] == "aborted"
    assert "stopped answering" in ended["reason"]
    # Both motors were told zero torque after the fault, and nothing else after that.
    for twin in run.sim.twins.values():
        after = twin.frames_since(1.0)
        assert after, "the motor heard nothing after the fault"
        last = after[-1]
        assert last.fields["kp"] == 0 and last.fields["kd"] == 0
        assert abs(last.fields["torque_nm"]) < 0.01


def test_a_legacy_firmware_rig_runs_and_ends_with_exit_motor_mode(tmp_path):
    from importlib import resources

    from benchrig.protocol import load_protocol, load_rig
    from benchrig.protocol.planner import make_plan
    from benchrig.runner import RunOptions, run_plan

    text = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()
    rig_path = tmp_path / "legacy-rig.yaml"
    rig_path.write_text(text.replace("protocol: mit-v3", "protocol: mit-legacy"))
    # The shortest fixture run: enter motor mode, stream a pose in legacy frames, exit.
    protocol, rig = load_protocol(FIXTURES / "pose_only.yaml"), load_rig(rig_path)
    seen = {}
    result = run_plan(
        make_plan(protocol, rig),
        protocol,
        rig,
        lambda t, a: "yes",
        RunOptions(out_dir=tmp_path, on_session=lambda s: seen.setdefault("sim", s.sim)),
    )
    assert result.outcome == "completed", result.reason
    for twin in seen["sim"].twins.values():
        kinds = [f.kind for f in twin.received]
        assert kinds[:2] == ["command", "enter"]  # zero command, then enter motor mode
        assert kinds.count("command") > 100  # the pose, streamed in legacy frames
        assert kinds[-1] == "exit"  # the last word: exit motor mode
        assert not seen["sim"].world.joints[twin.joint].active


def test_replay_tells_the_same_story_as_the_run(quick_pull_run, run_cli):
    import json

    from benchrig.record import describe

    story = describe(quick_pull_run.log)
    result = quick_pull_run.result
    assert story["run"]["outcome"] == result.outcome
    assert story["run"]["reason"] == result.reason
    assert story["run"]["exit_code"] == result.exit_code
    assert story["run"]["simulated"] is True
    assert len(story["steps"]) == result.steps_done == len(quick_pull_run.plan.steps)
    cli = run_cli("replay", str(result.log_path), "--json")
    assert cli.exit_code == 0, cli.stderr
    assert json.loads(cli.stdout)["run"] == story["run"]

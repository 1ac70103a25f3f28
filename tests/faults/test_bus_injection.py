"""One bad frame must never leave a motor energised: frames injected by another node on the
simulated rig's CAN channel during the ``hold`` step of a run (both motors at 1 A), for every
case of ``bus_injection.CASES``, asserting on the run's end, its log and the frames each twin
received last."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the helper bus_injection.py

from bus_injection import CASES, MOTOR_IDS, Injection, inject

from benchrig.devices import codec_for
from benchrig.record import describe

IGNORED = [c for c in CASES if c.expect_exit == 0]
ABORTED = [c for c in CASES if c.expect_exit == 3 and c.name != "unplugged"]


def _run(case, tmp_path) -> Injection:
    run = inject(case, tmp_path)
    assert not run.errors, run.errors
    assert run.injected_ns is not None, "the hold step never came"
    assert run.sim.node.handler_errors == 0, run.sim.node.last_handler_error
    assert run.sim.node.failure is None
    return run


def _safe_hex(protocol: str, motor_id: int) -> str:
    return bytes(codec_for(protocol).disable_frames(motor_id)[-1].data).hex()


def _assert_every_motor_ended_safe(run: Injection) -> None:
    for joint, motor_id in MOTOR_IDS.items():
        last = run.sim.twins[joint].last_frame()
        assert last.data_hex == _safe_hex(run.case.protocol, motor_id), (joint, last)
    assert run.result.safe_state_verified is True
    events = run.log.table("/run/event")
    safe = events[events["source"] == "safe state"]
    assert list(safe["level"]) == ["info"]
    assert "safe state verified" in safe["message"].iloc[0]
    assert run.log.metadata["benchrig.safe_state"]["verified"] == "true"


@pytest.mark.parametrize("case", IGNORED, ids=lambda c: c.name)
def test_frames_that_are_not_for_our_motors_are_counted_and_the_run_goes_on(case, tmp_path):
    run = _run(case, tmp_path)
    assert (run.result.outcome, run.result.exit_code) == ("completed", 0), run.result.reason
    _assert_every_motor_ended_safe(run)
    ignored = run.ignored()
    if case.name != "duplicates":
        # Each injected frame was classified and counted once, by its reason.
        assert sum(ignored.values()) == len(run.frames)
        if case.name in ("rtr", "legacy_rtr"):
            assert ignored == {"remote": 2}
        if case.name == "short":
            assert ignored == {"wrong_length": 4}
        if case.name == "flood":
            assert ignored == {"unknown_id": 5000}
        story = describe(run.log)
        kinds = [p["kind"] for p in story["problems"]]
        assert "ignored_frames" in kinds
        # The first ignored frame of each reason is an event in the log, naming the frame.
        warnings = run.log.table("/run/event")
        warnings = warnings[warnings["level"] == "warning"]["message"]
        assert {r for r in ignored if any(f"({r})" in m for m in warnings)} == set(ignored)
    else:
        assert ignored == {}  # a duplicate of a real reply is a reply
    # /can/rx records what came, remote flag included.
    rx = run.log.table("/can/rx")
    if case.name in ("rtr", "legacy_rtr"):
        assert rx["is_remote_frame"].sum() == 2


@pytest.mark.parametrize("case", ABORTED, ids=lambda c: c.name)
def test_a_foreign_command_or_a_position_jump_aborts_with_every_motor_safe(case, tmp_path):
    run = _run(case, tmp_path)
    assert (run.result.outcome, run.result.exit_code) == ("aborted", 3), run.result.reason
    assert case.expect_in_reason in run.result.reason
    _assert_every_motor_ended_safe(run)
    # The offending frame (or the jump) is an error event of the motor, in the log.
    events = run.log.table("/run/event")
    errors = events[(events["level"] == "error") & events["source"].str.startswith("motor ")]
    assert len(errors) >= 1
    message = errors["message"].iloc[0]
    assert case.expect_in_reason.split(":")[0] in message
    if case.action is None:
        first = run.frames[0]
        width = 8 if first.is_extended_id else 3
        assert f"0x{first.arbitration_id:0{width}X} [{first.dlc}]" in message
    else:
        assert "position jumped" in message and "rad" in message
    # Both motors were told their safe sequence within a few control periods of the frame.
    assert run.safe_s() is not None
    problems = [p["kind"] for p in describe(run.log)["problems"]]
    assert "event" in problems and "outcome" in problems


def test_an_unplugged_adapter_is_reported_loudly_as_a_safe_state_not_reached(tmp_path, run_cli):
    case = next(c for c in CASES if c.name == "unplugged")
    run = _run(case, tmp_path)
    assert (run.result.outcome, run.result.exit_code) == ("aborted", 3)
    assert run.result.reason.startswith("SAFE STATE NOT REACHED: motors A, D may still be ")
    assert run.result.safe_state_verified is False
    # Nothing could reach the motors: the last frames they received are the 1 A commands, and
    # the log says so rather than pretending otherwise.
    kt = 0.78
    for joint in MOTOR_IDS:
        last = run.sim.twins[joint].last_frame()
        assert last.kind == "command"
        assert abs(last.fields["torque_nm"]) == pytest.approx(kt, abs=0.02)
    assert run.log.metadata["benchrig.safe_state"]["verified"] == "false"
    story = describe(run.log)
    alarm = [p for p in story["problems"] if p["kind"] == "safe_state"]
    assert alarm and alarm[0]["message"].startswith("SAFE STATE NOT VERIFIED")
    events = run.log.table("/run/event")
    assert "SAFE STATE NOT VERIFIED" in events[events["source"] == "safe state"]["message"].iloc[0]
    # The report carries the alarm as the reason the run ended.
    out = tmp_path / "report"
    cli = run_cli("report", str(run.result.log_path), "--out", str(out))
    assert cli.exit_code == 1
    assert "SAFE STATE NOT REACHED" in (out / "report.md").read_text()

"""A person rehearsing on the twin from a terminal (pexpect on a pseudo-terminal): prompts that
say where and what, the twin's display, mistyped and corrected readings, undo, skip, Ctrl-C at
a prompt, the hold limit, --yes, and `operator: null`; asserted on the log and the last frames
the twins were sent."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchrig.devices import STANDARD_GRAVITY_M_S2, ZERO_COMMAND, V3MitCodec
from benchrig.record import open_log

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"

LB_N = 0.45359237 * STANDARD_GRAVITY_M_S2
#: A pull of two readings taken right after the ramp (no hold step: the prompt is the hold).
HELD_PULL = """\
protocol: held_pull
configurations:
  - {name: baseline, preset: baseline}
steps:
  - set_geometry: {}
  - pose: {foot: [-2 cm, -20 cm], speed: 0.3 m/s}
  - clamp: {}
  - ramp_current: {to: 1 A, duration: 0.2 s}
  - sample_scale: {samples: 2}
  - ramp_current: {to: 0 A, duration: 0.1 s}
  - release: {}
"""
MOTOR_IDS = {"A": 104, "D": 105}


def _run_dir(out: Path) -> Path:
    (run_dir,) = out.iterdir()
    return run_dir


def _prompts(log) -> pd.DataFrame:
    return log.table("/protocol/prompt").reset_index(drop=True)


def _last_tx_frames_are_zero_torque(log) -> None:
    """The last frame sent to each motor (what its twin last heard) is the zero-torque frame."""
    tx = log.table("/can/tx")
    for motor_id in MOTOR_IDS.values():
        zero = V3MitCodec().encode_command(motor_id, ZERO_COMMAND)
        sent = tx[tx["arbitration_id"] == zero.arbitration_id]
        assert sent["data_hex"].iloc[-1] == zero.data.hex(), motor_id
    assert log.metadata["benchrig.safe_state"]["verified"] == "true"


def _ramped_down_after(log, t_ns: int) -> None:
    """After ``t_ns`` the commanded current of A came down through intermediate values."""
    commands = log.table("/motor/A/command")
    after = commands[commands["log_time_ns"] > t_ns]["current_a"].dropna().astype(float)
    values = np.abs(after.to_numpy())
    assert values.size and values[0] > 0.8
    assert ((values > 0.2) & (values < 0.8)).sum() >= 10, "no ramp down"
    assert values[-1] < 0.01


def test_a_person_types_mistypes_undoes_skips_and_stops_at_a_prompt(terminal, manual_rig, tmp_path):
    rig = manual_rig()
    out = tmp_path / "runs"
    protocol = FIXTURES / "typed_pull.yaml"
    rehearse = ["--rehearse", "--operator", "ada"]
    term = terminal("run", str(protocol), "--rig", str(rig), "--out", str(out), *rehearse)
    shown = term.answer(r"\[baseline · repeat 1 of 2\] Clamp the foot to the rail", "")
    assert "press Enter or type y" in shown and "the twin does it: clamp" in shown
    shown = term.answer(r"reading 1 of 3\] Read the crane scale", "ten")
    assert re.search(r"\(current held: A [+-]1\.00 A, D [+-]1\.00 A\)", shown)
    assert re.search(r"scale display \(twin\): \d+\.\d kg \(steps of 0\.1 kg, ", shown)
    assert "kg, N or lb" in shown
    term.answer("not taken: 'ten' is not a scale reading", "5 g")
    term.answer("not taken: unit 'g' is not accepted", "")  # look at the display again
    term.answer(r"scale display \(twin\)", "3.0")
    term.answer("reading 2 of 3", "undo")
    term.answer(r"took back reading 1 \('3\.0'\): type reading 1 again", "29.4 N")
    term.answer("reading 2 of 3", "6.6 lb")
    term.answer("reading 3 of 3", "skip")
    term.answer(r"\[baseline · repeat 1 of 2\] Release the foot", "y")
    term.answer(r"\[baseline · repeat 2 of 2\] Clamp", "maybe")
    term.answer("'maybe': press Enter or type y once done", "y")
    term.expect(r"repeat 2 of 2 · reading 1 of 3")
    term.expect("> ")
    term.child.sendintr()  # Ctrl-C at the prompt
    assert term.finish() == 130

    run_dir = _run_dir(out)
    log = open_log(run_dir / "run.mcap")
    assert log.metadata["benchrig"]["operator"] == "ada"
    assert log.metadata["benchrig"]["rehearsal"] == "true"
    prompts = _prompts(log)
    first = prompts[(prompts["repeat"] == 0) & (prompts["expects"] == "reading")]
    outcomes = ["rejected", "rejected", "reading", "undo", "reading", "reading", "skipped"]
    assert list(first["outcome"]) == outcomes
    assert list(first["answer"]) == ["ten", "5 g", "3.0", "undo", "29.4 N", "6.6 lb", "skip"]
    assert set(prompts["answered_by"].dropna()) == {"operator"}
    answered = prompts.dropna(subset=["answered_ns"])
    assert (answered["asked_ns"] < answered["answered_ns"]).all()
    undo = first[first["outcome"] == "undo"].iloc[0]
    taken_back = first[first["answer"] == "3.0"].iloc[0]
    assert undo["undoes_ns"] == taken_back["answered_ns"]
    # Every reading typed is in the log (the one taken back too), at the time it was answered.
    samples = log.table("/scale/sample")
    assert list(samples["raw"]) == ["3.0", "29.4 N", "6.6 lb"]
    assert list(samples["log_time_ns"]) == list(first[first["outcome"] == "reading"]["answered_ns"])
    # The prompt left by Ctrl-C is logged unanswered; the run ramped down and ended safe.
    last = prompts.iloc[-1]
    assert (last["outcome"], last["repeat"]) == ("interrupted", 1)
    assert pd.isna(last["answer"]) and pd.isna(last["answered_ns"])
    lifecycle = log.table("/run/lifecycle")
    ended = lifecycle[lifecycle["event"] == "ended"].iloc[0]
    assert (ended["outcome"], ended["exit_code"]) == ("interrupted", 130)
    _ramped_down_after(log, int(last["asked_ns"]))
    _last_tx_frames_are_zero_torque(log)
    # The report takes the two readings kept (never the one taken back), counts the skip, and
    # says the run was a rehearsal.
    report = json.loads((run_dir / "report.json").read_text())
    (run,) = report["runs"]
    assert run["rehearsal"] is True
    (config,) = run["configurations"]
    repeat = config["repeats"][0]
    assert repeat["samples_n"] == pytest.approx([29.4, 6.6 * LB_N], abs=1e-6)
    assert repeat["readings_missing"] == 1
    assert repeat["predicted_scale_n"] is not None and repeat["motor_states"] > 10
    assert any("1 reading missing" in w for w in run["warnings"])
    assert "simulated, rehearsal" in (run_dir / "report.md").read_text()


def test_operator_null_yes_and_the_hold_limit(terminal, manual_rig, tmp_path):
    """A simulated rig with `operator: null` asks the person (no --rehearse needed); --yes
    confirms the clamp and release but never types a reading; a reading not typed within the
    rig's hold limit ramps the current down, the prompt says so, and the reading then typed is
    judged over the hold, with the rest of the step not asked."""
    rig = manual_rig(operator=None, hold_s=1.0)
    out = tmp_path / "runs"
    protocol = tmp_path / "held_pull.yaml"
    protocol.write_text(HELD_PULL)
    term = terminal("run", str(protocol), "--rig", str(rig), "--out", str(out), "--yes")
    shown = term.expect(r"\[baseline · reading 1 of 2\] Read the crane scale")
    assert "operator (--yes): [baseline] Clamp the foot to the rail. -> yes" in shown
    term.expect("> ")
    notice = term.expect(r"read while it was held, or 'skip'")
    assert "held 1 s waiting for an answer" in notice and "ramped down to 0 A" in notice
    term.expect("> ")
    time.sleep(0.6)  # the person takes a moment more: the current stays down meanwhile
    term.child.sendline("1.0")
    code = term.finish()

    run_dir = _run_dir(out)
    log = open_log(run_dir / "run.mcap")
    assert log.metadata["benchrig"]["rehearsal"] == "true"
    assert log.metadata["benchrig"]["operator"] != "simulated-operator"
    prompts = _prompts(log)
    assert list(prompts["answered_by"]) == ["--yes", "operator", "--yes"]
    reading = prompts[prompts["expects"] == "reading"].iloc[0]
    asked, held, answered = (int(reading[k]) for k in ("asked_ns", "held_until_ns", "answered_ns"))
    assert asked + 0.9e9 < held < answered
    events = log.table("/run/event")
    assert "hold limit" in set(events["source"])
    _ramped_down_after(log, held - 1)
    commands = log.table("/motor/A/command")
    between = commands[
        (commands["log_time_ns"] > held + 0.4e9) & (commands["log_time_ns"] < answered)
    ]
    assert between["current_a"].dropna().abs().max() < 0.01  # no current while still waiting
    steps = log.table("/protocol/step")
    sampled = steps[(steps["kind"] == "sample_scale") & (steps["event"] == "end")].iloc[0]
    assert "1 of 2 readings typed, 1 not asked (hold limit)" in sampled["detail"]
    lifecycle = log.table("/run/lifecycle")
    assert lifecycle["outcome"].iloc[-1] == "completed"
    report = json.loads((run_dir / "report.json").read_text())
    assert code == report["exit_code"], term.transcript
    (config,) = report["runs"][0]["configurations"]
    (window,) = config["repeats"][0]["windows"]
    assert (window["start_ns"], window["end_ns"]) == (asked, held)
    assert config["repeats"][0]["readings_missing"] == 1
    assert config["predicted"]["mean_n"] is not None
    _last_tx_frames_are_zero_torque(log)

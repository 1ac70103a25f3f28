"""The log survives the worst: a full disk mid-run, SIGKILL mid-ramp; and live interlocks."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import pytest

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import open_log
from benchrig.runner import RunOptions, run_plan

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"


def _yes(text: str, action: str | None) -> str:
    return "yes"


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 400 kB tmpfs: a run fills it within seconds (needs root; skipped otherwise)."""
    mount = tmp_path / "small"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=400k", "tmpfs", str(mount)],
        capture_output=True,
        check=False,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_stops_the_run_safely_and_keeps_what_was_written(small_disk):
    protocol, rig = load_protocol(FIXTURES / "quick_pull.yaml"), load_rig(None)
    plan = make_plan(protocol, rig)
    seen = {}
    result = run_plan(
        plan,
        protocol,
        rig,
        _yes,
        RunOptions(out_dir=small_disk, on_session=lambda s: seen.setdefault("sim", s.sim)),
    )
    assert result.outcome == "aborted"
    assert result.exit_code == 3
    assert "cannot be written" in result.reason
    for twin in seen["sim"].twins.values():
        last = twin.received[-1]
        assert last.fields["kp"] == 0 and last.fields["kd"] == 0
        assert abs(last.fields["torque_nm"]) < 0.01
    # What reached the disk opens (as a cut log), started and with the run's first steps.
    log = open_log(result.log_path)
    assert log.integrity.truncated
    assert len(log.table("/can/tx")) > 100
    assert log.table("/run/lifecycle")["event"].iloc[0] == "started"


def test_sigkill_mid_ramp_leaves_a_log_with_everything_older_than_half_a_second(tmp_path, run_cli):
    out = tmp_path / "runs"
    command = [
        sys.executable,
        "-m",
        "benchrig",
        "run",
        str(FIXTURES / "one_pull.yaml"),
        "--out",
        str(out),
    ]
    stderr_path = tmp_path / "stderr.txt"
    with stderr_path.open("wb") as stderr:
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr)
    try:
        log_path = _wait_for_ramp(out, process, stderr_path)
        killed_ns = time.time_ns()
        os.kill(process.pid, signal.SIGKILL)
        process.wait(10)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(10)
    log = open_log(log_path)
    assert log.integrity.truncated
    newest = max(int(log.log_times_ns(topic).max()) for topic in ("/can/tx", "/motor/A/state"))
    assert killed_ns - newest < 0.5e9, f"lost {(killed_ns - newest) / 1e9:.2f} s"
    steps = log.table("/protocol/step")
    assert "ramp_current" in set(steps["kind"])
    # The cut log is read by the other commands (in this process: the kill above is the one
    # process boundary this test is about).
    replay = run_cli("replay", str(log_path))
    assert replay.exit_code == 0, replay.stderr
    assert "never ended" in replay.stdout
    export = run_cli("export", str(log_path), "--to", "csv", str(tmp_path / "csv"))
    assert export.exit_code == 0, export.stderr
    exported = (tmp_path / "csv" / "can.tx.csv").read_text().splitlines()
    assert len(exported) == 1 + len(log.table("/can/tx"))  # a header, then every frame


def _wait_for_ramp(out: Path, process: subprocess.Popen, stderr: Path) -> Path:
    """The log path, once the run is 0.2 s into its current ramp (read from the live log)."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"the run ended early: {stderr.read_text()}")
        logs = list(out.glob("*/run.mcap"))
        if logs:
            try:
                steps = open_log(logs[0]).table("/protocol/step")
            except Exception:
                steps = None
            if steps is not None and len(steps):
                ramps = steps[(steps["kind"] == "ramp_current") & (steps["event"] == "start")]
                if len(ramps):
                    time.sleep(0.2)
                    return logs[0]
        time.sleep(0.05)
    raise AssertionError("the run never reached a ramp")


FORCE_PROTOCOL = """\
protocol: along_x
configurations: [{name: baseline}]
steps:
  - set_geometry: {}
  - pose: {foot: [0.0 m, -0.24 m], speed: 0.3 m/s}
  - clamp: {}
  - ramp_current: {to: 1 A, duration: 0.3 s}
  - hold: {duration: 0.2 s}
  - sample_scale: {samples: 3, timeout: 2 s}
  - ramp_current: {to: 0 A, duration: 0.1 s}
  - release: {}
"""


def test_the_live_foot_force_ceiling_aborts_a_pull_stronger_than_planned(tmp_path):
    # At (0, -0.24) m the force is almost all along x: the plan predicts about 9 N. Motors
    # twice as strong as the rig believes pull about 18 N, which only the scale can tell.
    text = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()
    rig_path = tmp_path / "rig.yaml"
    rig_path.write_text(text.replace("foot_force_max: 250 N", "foot_force_max: 15 N"))
    protocol_path = tmp_path / "along_x.yaml"
    protocol_path.write_text(FORCE_PROTOCOL)
    protocol, rig = load_protocol(protocol_path), load_rig(rig_path)
    plan = make_plan(protocol, rig)
    result = run_plan(
        plan,
        protocol,
        rig,
        _yes,
        RunOptions(out_dir=tmp_path, sim_faults=["torque_constant_error=2.0"]),
    )
    assert result.outcome == "aborted", result.reason
    assert result.exit_code == 3
    assert "above the rig's foot force ceiling 15 N" in result.reason


def test_runs_leave_no_stray_files_outside_their_directory(quick_pull_live):
    # The session's quick_pull run had a folder of its own as its output folder (its live .rrd
    # went to another): the run wrote nothing there but its run directory.
    result = quick_pull_live.run.result
    assert result.outcome == "completed", result.reason
    assert result.run_dir.parent == quick_pull_live.out_dir
    assert [p.name for p in quick_pull_live.out_dir.iterdir()] == [result.run_dir.name]

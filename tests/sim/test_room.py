"""The simulated rig in a process of its own (``SimRoom``): the drivers reach its twins over the
inter-process CAN wire and the ptys exactly as the in-process rig's, the log gets the same kinds
of records, the operator acts there, what the child refuses is refused here with its words, a
child that dies mid-stream is a fault that stops the stream with the log kept, and no child
outlives its parent's pipe."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from benchrig.errors import BenchrigError
from benchrig.protocol import load_rig
from benchrig.record import Recorder, open_log
from benchrig.runner.programs import HoldPosition, Limp
from benchrig.runner.rigs import RigSession, open_rig
from benchrig.runner.streamer import Streamer
from benchrig.sim.host import SimRoom, SimRoomGone


def _open(
    tmp_path: Path, name: str, faults: list[str] | None = None
) -> tuple[RigSession, Recorder]:
    recorder = Recorder(tmp_path / f"{name}.mcap")
    recorder.start({"benchrig": {"rig_name": "simulated-bench"}}, [])
    session = open_rig(
        load_rig(None),
        recorder,  # type: ignore[arg-type]
        lambda text, action: "yes",
        faults or [],
        in_process=False,
    )
    return session, recorder


def _stream(session: RigSession, seconds: float) -> Streamer:
    streamer = Streamer(session.bench.motors, 500.0)
    streamer.set_program(Limp())
    streamer.start()
    try:
        streamer.wait(seconds)
    finally:
        streamer.stop()
    return streamer


@pytest.fixture(scope="module")
def streamed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A short stream on the out-of-process rig: what the parent sent and the child saw."""
    tmp = tmp_path_factory.mktemp("room")
    session, recorder = _open(tmp, "room")
    try:
        assert isinstance(session.sim, SimRoom)
        pid = session.sim.pid
        for motor in session.bench.motors.values():
            motor.enable()
        answer = session.ask.ask  # the twin's operator, in the child
        from benchrig.runner.operator import Prompt

        clamped = answer(Prompt("clamp the foot", "clamp")).text
        answer(Prompt("release the foot", "release"))
        answer(Prompt("lower the leg onto the carriage", "set_ground y=-0.3"))
        streamer = _stream(session, 0.4)
        streamer.check()
        safe = session.bench.make_safe()
        session.bench.wait_bus_quiet()
        replies = {n: m.replies_received for n, m in session.bench.motors.items()}
        counters = session.sim.counters()
        transcript = session.sim.operator.transcript
    finally:
        session.close()
        recorder.close("completed", "test")
    return {
        "pid": pid,
        "clamped": clamped,
        "safe": safe,
        "replies": replies,
        "counters": counters,
        "transcript": transcript,
        "log": tmp / "room.mcap",
        "session": session,
    }


def test_the_childs_twins_answer_every_frame_the_drivers_send(streamed):
    counters = streamed["counters"]
    log = open_log(streamed["log"])
    for name, replies in streamed["replies"].items():
        commands = len(log.messages(f"/motor/{name}/command"))
        assert commands > 50
        assert counters[name]["received"] >= commands  # enable and the safe sequence besides
        assert replies == counters[name]["replies"]  # every answer of the child came back
    assert streamed["safe"].verified


def test_the_log_has_the_same_kinds_of_records_as_in_process(streamed):
    log = open_log(streamed["log"])
    topics = set(log.topics)
    for topic in ("/motor/A/state", "/motor/A/command", "/motor/D/state", "/can/rx", "/can/tx"):
        assert topic in topics, topics
    assert "/sim/ground" in topics  # the rail's log, written by the child, recorded here
    assert len(log.messages("/motor/A/state")) >= streamed["replies"]["A"]


def test_the_operator_acts_in_the_child(streamed):
    assert streamed["clamped"].startswith("clamped: foot held at")
    asked = [asked for asked, _ in streamed["transcript"]]
    assert asked[:2] == ["clamp", "release"] and asked[2].startswith("set_ground y=-0.3")


def test_closing_ends_the_child(streamed):
    with pytest.raises(ProcessLookupError):
        os.kill(streamed["pid"], 0)
    with pytest.raises(SimRoomGone):
        streamed["session"].sim.counters()


def test_a_fault_the_child_refuses_is_refused_with_its_words():
    with pytest.raises(BenchrigError, match=r"motor .Z. unknown"):
        SimRoom(instant=True, faults=["motor_silent=Z@1"]).start()


def test_a_child_that_dies_mid_stream_stops_it_and_the_log_is_kept(tmp_path):
    session, recorder = _open(tmp_path, "killed")
    try:
        for motor in session.bench.motors.values():
            motor.enable()
        motors = session.bench.motors
        streamer = Streamer(motors, 500.0)
        held = {name: motor.state.position_rad for name, motor in motors.items()}
        streamer.set_program(HoldPosition(held, dict.fromkeys(held, 2.0), dict.fromkeys(held, 0.1)))
        streamer.start()
        time.sleep(0.1)
        assert isinstance(session.sim, SimRoom)
        os.kill(session.sim.pid, signal.SIGKILL)
        with pytest.raises(BenchrigError):
            streamer.wait(3.0)  # the wire is gone: the stream stops
        streamer.stop()
        # The last frames that reached the wire were holds, and nothing more gets out: the
        # safe state says it is not verified rather than claim it.
        report = session.bench.make_safe()
        assert not report.verified
        assert all("Broken pipe" in " ".join(m.errors) for m in report.motors.values())
        with pytest.raises(SimRoomGone):
            session.sim.counters()  # what only the child knows is gone with it, said so
    finally:
        session.close()
        recorder.close("failed", "the simulated rig died")
    log = open_log(tmp_path / "killed.mcap")
    assert log.integrity.finished and not log.integrity.problems
    assert len(log.messages("/motor/A/command")) > 10


_PARENT = """
import os, sys
from benchrig.sim.host import SimRoom
room = SimRoom(instant=True).start()
print(room.pid, flush=True)
sys.stdin.readline()
os._exit(1)  # dies without closing anything
"""


def _running(pid: int) -> bool:
    """True while ``pid`` runs (an ended process its new parent has not reaped yet is not)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_the_child_ends_when_its_parent_dies():
    with subprocess.Popen(
        [sys.executable, "-c", _PARENT], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    ) as parent:
        assert parent.stdout is not None and parent.stdin is not None
        child = int(parent.stdout.readline())
        assert _running(child)
        parent.stdin.write("\n")
        parent.stdin.flush()
        parent.wait(timeout=5.0)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        if not _running(child):
            return
        time.sleep(0.02)
    os.kill(child, signal.SIGKILL)
    pytest.fail("the simulated rig's process outlived its parent")


def test_each_command_is_logged_at_its_frames_send_time(streamed):
    """The loop logs its commands after its frames went out, with the frames' send time."""
    log = open_log(streamed["log"])
    sent_ns = {round(float(t) * 1e9) for t in log.columns("/can/tx").objects("timestamp")}
    for name in ("A", "D"):
        logged_ns = [int(t) for t in log.columns(f"/motor/{name}/command").objects("log_time_ns")]
        assert len(logged_ns) > 50 and set(logged_ns) <= sent_ns

"""Run a plan on a rig and record it: the one place that owns device lifetimes.

Every exit path (end, exception, Ctrl-C, SIGTERM, a device fault) sends every motor its safe
sequence (V3 zero torque; legacy zero, then exit motor mode), verifies it and logs whether it
was reached, closes every device, and closes the log with the reason the run ended. A safe
state that cannot be verified makes the run abort with exit 3, whatever else happened.
"""

from __future__ import annotations

import contextlib
import getpass
import json
import logging
import signal
import socket
import subprocess
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from benchrig import __version__
from benchrig.errors import BenchrigError, FaultError, RunInterrupted
from benchrig.model.legs import joint_map
from benchrig.plan import Plan, PlanStep
from benchrig.protocol.loader import Loaded
from benchrig.protocol.rig_schema import Rig
from benchrig.protocol.schema import Protocol
from benchrig.record.recorder import Recorder
from benchrig.runner.bench import Ask, Bench
from benchrig.runner.executor import StepExecutor
from benchrig.runner.programs import CurrentRamp, HoldPosition, LegPrograms, Program
from benchrig.runner.rigs import RigSession, open_rig, rehearses
from benchrig.runner.safe_state import SafeStateReport, signals_deferred
from benchrig.runner.streamer import Streamer

log = logging.getLogger(__name__)

LOG_NAME = "run.mcap"
#: Time the graceful stop takes to ramp the currents to zero after a first Ctrl-C.
GRACEFUL_RAMP_S = 0.3


@dataclass
class RunOptions:
    """What the caller decides about a run (the CLI fills these from its options)."""

    out_dir: Path = Path("runs")
    operator: str | None = None
    sim_faults: list[str] = field(default_factory=list)
    on_step: Callable[[PlanStep], None] | None = None
    on_started: Callable[[Path, bool], None] | None = None
    on_session: Callable[[RigSession], None] | None = None
    extra_sinks: list[Any] = field(default_factory=list)
    #: A person answers a simulated rig's prompts (``benchrig run --rehearse``).
    rehearse: bool = False


@dataclass
class RunResult:
    """How the run ended and where its evidence is."""

    run_dir: Path
    log_path: Path
    outcome: str  # completed | aborted | interrupted
    reason: str
    exit_code: int
    steps_done: int
    simulated: bool
    frames_on_twin_bus: int | None = None
    #: True when every motor's last frames were its safe sequence; None if no rig was opened.
    safe_state_verified: bool | None = None


class RecorderFailed(FaultError):
    """The recorder could not write (disk full, I/O error): the run stops safely."""


class _Tee:
    """Sends everything the bench produces to the recorder and any extra sinks (live views)."""

    def __init__(self, recorder: Recorder, extra: list[Any]) -> None:
        self.recorder = recorder
        self.extra = extra

    def write(self, topic: str, message: dict[str, Any], log_time_ns: int | None = None) -> None:
        t = time.time_ns() if log_time_ns is None else log_time_ns
        self.recorder.write(topic, message, t)
        for sink in self.extra:
            sink.write(topic, message, t)

    def write_can(self, msg: Any, direction: str, bus: str) -> None:
        self.recorder.write_can(msg, direction, bus)  # type: ignore[arg-type]

    def to_extras(self, topic: str, message: dict[str, Any]) -> None:
        """A message the recorder writes itself (the lifecycle), for the live sinks only."""
        t = time.time_ns()
        for sink in self.extra:
            sink.write(topic, message, t)

    def check(self) -> None:
        """Raise if the recorder failed (a full disk): a run that cannot be logged stops."""
        error = self.recorder.error
        if error is not None:
            raise RecorderFailed(f"the log cannot be written any more: {error}") from error


def run_directory(out_dir: Path, protocol_name: str) -> Path:
    """``out_dir/<UTC timestamp>-<protocol>/``, made unique if two runs start in one second."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    base = out_dir / f"{stamp}-{protocol_name}"
    candidate, n = base, 1
    while True:
        try:
            candidate.mkdir(parents=True, exist_ok=False)
            return candidate
        except FileExistsError:
            n += 1
            candidate = base.with_name(f"{base.name}-{n}")


def _git_describe(folder: Path) -> str:
    try:
        done = subprocess.run(
            ["git", "-C", str(folder), "describe", "--always", "--dirty", "--tags"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""


def _metadata(
    protocol: Loaded[Protocol], rig: Loaded[Rig], plan: Plan, operator: str | None, rehearsal: bool
) -> dict[str, dict[str, str]]:
    # A rehearsal is run by a person: the rig's operator (the twin's) did not run it.
    who = operator or (None if rehearsal else rig.model.operator) or _user()
    return {
        "benchrig": {
            "version": __version__,
            "git_describe": _git_describe(protocol.path.resolve().parent),
            "host": socket.gethostname(),
            "operator": who,
            "rig_name": rig.model.rig,
            "simulated": "true" if rig.model.simulated else "false",
            "rehearsal": "true" if rehearsal else "false",
            "start_time": datetime.now(UTC).isoformat(),
            "protocol_name": plan.protocol,
            "protocol_path": str(protocol.path),
            "protocol_sha256": protocol.sha256,
            "rig_path": str(rig.path),
            "rig_sha256": rig.sha256,
        },
        "model": plan.model_record(),
    }


def _user() -> str:
    try:
        return getpass.getuser()
    except (OSError, KeyError):
        return "unknown"


@contextlib.contextmanager
def _terminate_raises() -> Iterator[None]:
    """SIGTERM raises ``RunInterrupted`` in the main thread (SIGINT already raises
    KeyboardInterrupt), so both take the safe path of an interrupt."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_term(signum: int, frame: Any) -> None:
        raise RunInterrupted("terminated by SIGTERM")

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@dataclass
class _Ending:
    """How a run ended, as it goes to the lifecycle message, the log's summary and the exit code."""

    outcome: str = "completed"
    reason: str = "all steps done"
    traceback: str | None = None
    exit_code: int = 0

    def abort(self, reason: str, exit_code: int = 3) -> None:
        self.outcome, self.reason, self.exit_code = "aborted", reason, exit_code


def _ending_of(err: BaseException, session: RigSession | None) -> _Ending:
    """The ending an exception out of the run means (interrupt, fault, or a failure to start)."""
    ending = _Ending(traceback=traceback.format_exc())
    if isinstance(err, KeyboardInterrupt | RunInterrupted):
        ending.outcome, ending.exit_code = "interrupted", 130
        ending.reason = (
            str(err) if isinstance(err, RunInterrupted) else "interrupted by the operator (Ctrl-C)"
        )
        return ending
    ending.abort(f"{type(err).__name__}: {err}")
    if isinstance(err, BenchrigError) and not isinstance(err, FaultError) and session is None:
        ending.exit_code = err.exit_code  # the rig could not be built: nothing moved
    return ending


def run_plan(
    plan: Plan, protocol: Loaded[Protocol], rig: Loaded[Rig], ask: Ask, options: RunOptions
) -> RunResult:
    """Execute ``plan`` on ``rig``, recording to a new run directory; never raises for a fault
    or an interrupt (the result says how it ended), only for a problem before anything moved."""
    run_dir = run_directory(options.out_dir, plan.protocol)
    log_path = run_dir / LOG_NAME
    recorder = Recorder(log_path)
    attachments = [
        ("protocol.yaml", "application/yaml", protocol.source.raw),
        ("rig.yaml", "application/yaml", rig.source.raw),
        ("plan.json", "application/json", plan.to_json()),
    ]
    rehearsal = rehearses(rig.model, options.rehearse)
    recorder.start(
        _metadata(protocol, rig, plan, options.operator, rehearsal),
        attachments,
        protocol=plan.protocol,
        rig=rig.model.rig,
        simulated=rig.model.simulated,
    )
    sink = _Tee(recorder, options.extra_sinks)
    run_info = {"protocol": plan.protocol, "rig": rig.model.rig, "simulated": rig.model.simulated}
    sink.to_extras("/run/lifecycle", {"event": "started", **run_info})
    ending = _Ending()
    progress = {"done": 0}
    session: RigSession | None = None
    frames: int | None = None
    safe: SafeStateReport | None = None
    try:
        with _terminate_raises():
            session = open_rig(rig, sink, ask, options.sim_faults, options.rehearse)
            if options.on_session is not None:
                options.on_session(session)
            if options.on_started is not None:
                options.on_started(run_dir, rig.model.simulated)
            if session.rehearsal:
                sink.write(
                    "/run/event",
                    {
                        "level": "info",
                        "source": "rehearsal",
                        "message": (
                            "rehearsal on the twin: a person answers every prompt and types the "
                            "readings; the twins do the physical part"
                        ),
                    },
                )
            _execute(plan, session.bench, sink, session.ask, options, progress)
    except (KeyboardInterrupt, Exception) as err:
        ending = _ending_of(err, session)
    finally:
        with signals_deferred():
            if session is not None:
                safe = _make_safe(session, sink, recorder)
                frames = session.frames_seen()
                _stop_bench(session, recorder, safe, ending)
            _close_log(recorder, sink, run_info, ending, log_path)
    return RunResult(
        run_dir,
        log_path,
        ending.outcome,
        ending.reason,
        ending.exit_code,
        progress["done"],
        rig.model.simulated,
        frames,
        None if safe is None else safe.verified,
    )


def _stop_bench(
    session: RigSession, recorder: Recorder, safe: SafeStateReport, ending: _Ending
) -> None:
    """After the safe state: close every device and log the bus counters; an unverified safe
    state or a failed close turns the ending into an abort (exit 3)."""
    if not safe.verified:
        ending.outcome, ending.exit_code = "aborted", 3
        ending.reason = f"{safe.alarm()}; the run had ended: {ending.reason}"
    session.bench.wait_bus_quiet()  # the control loop does not wait for replies: they may trail
    close_error = _close_quietly(session)
    _record_bus_counters(session, recorder)
    if close_error and ending.outcome == "completed":
        ending.abort(f"closing the bench failed: {close_error}")


def _close_log(
    recorder: Recorder, sink: _Tee, run_info: dict[str, Any], ending: _Ending, log_path: Path
) -> None:
    """The ``ended`` lifecycle message and the log's summary; a log that cannot be written any
    more makes the run an abort."""
    if recorder.error is not None and ending.outcome != "aborted":
        ending.abort(f"the log cannot be written any more: {recorder.error}")
    sink.to_extras(
        "/run/lifecycle",
        {
            "event": "ended",
            **run_info,
            "outcome": ending.outcome,
            "reason": ending.reason,
            "traceback": ending.traceback,
            "exit_code": ending.exit_code,
        },
    )
    try:
        recorder.close(ending.outcome, ending.reason, ending.traceback, ending.exit_code)
    except (OSError, TimeoutError) as err:  # the log keeps what reached the disk
        log.error("closing the log %s failed: %s", log_path, err)


def _make_safe(session: RigSession, sink: _Tee, recorder: Recorder) -> SafeStateReport:
    """Every motor's safe sequence, verified; the verdict goes to the log as an event and
    the ``benchrig.safe_state`` metadata (loudly, as an error, when it failed)."""
    safe = session.bench.make_safe()
    level = "info" if safe.verified else "error"
    if not safe.verified:
        log.critical("%s", safe.alarm())
    try:
        sink.write(
            "/run/event", {"level": level, "source": "safe state", "message": safe.summary()}
        )
        recorder.add_metadata("benchrig.safe_state", safe.metadata())
    except Exception as err:  # the verdict is in the reason too: the log must not stop it
        log.error("recording the safe state failed: %s", err)
    return safe


def _record_bus_counters(session: RigSession, recorder: Recorder) -> None:
    """Per bus, the frames ignored by reason (and absorbed failures), as ``benchrig.can``."""
    try:
        counters = session.bench.can_counters()
        recorder.add_metadata(
            "benchrig.can", {bus: json.dumps(c, sort_keys=True) for bus, c in counters.items()}
        )
    except Exception as err:
        log.error("recording the CAN bus counters failed: %s", err)


def _close_quietly(session: RigSession) -> str | None:
    try:
        session.close()
    except BenchrigError as err:
        log.error("closing the bench: %s", err)
        return str(err)
    return None


def _execute(
    plan: Plan, bench: Bench, sink: Any, ask: Ask, options: RunOptions, progress: dict[str, int]
) -> None:
    """Enable, stream, run every step, and stop safely; counts finished steps in ``progress``."""
    for motor in bench.motors.values():
        motor.enable()

    def event(level: str, message: str) -> None:
        sink.write("/run/event", {"level": level, "source": "streamer", "message": message})

    missed_max = min(spec.missed_replies_max for spec in bench.rig.motors.values())
    streamer = Streamer(
        bench.motors, plan.control_rate_hz, missed_replies_max=missed_max, on_event=event
    )
    executor = StepExecutor(plan, bench, streamer, sink, ask)
    streamer.interlock = executor.check_interlock
    streamer.set_program(_hold_here(bench, executor))
    streamer.start()
    try:
        for step in plan.steps:
            if options.on_step is not None:
                options.on_step(step)
            executor.run(step)
            progress["done"] += 1
        _ramp_down(streamer, executor)
    except (KeyboardInterrupt, RunInterrupted):
        # A second Ctrl-C during the ramp lands here: straight to the safe state below.
        with contextlib.suppress(KeyboardInterrupt, RunInterrupted, BenchrigError):
            _ramp_down(streamer, executor)
        raise
    finally:
        streamer.stop()  # the caller then sends and verifies the safe state (run_plan)
    streamer.check()


def _hold_here(bench: Bench, executor: StepExecutor) -> Program:
    """Every leg held where its motors first answered (pose gains), until the first step."""
    holds: dict[str, Program] = {}
    for leg in executor.legs:
        kp, kd = executor.gains("pose", leg)
        here = {j: bench.motors[name].state.position_rad for j, name in joint_map(leg).items()}  # type: ignore[union-attr]
        holds[leg] = HoldPosition(here, kp, kd)
    return holds[""] if "" in holds else LegPrograms(holds)


def _ramp_down(streamer: Streamer, executor: StepExecutor) -> None:
    """Bring the currents to zero over a short ramp (if any flows), then the caller disables."""
    program = streamer.current_program()
    if isinstance(program, CurrentRamp):  # mid-ramp: start from where the ramp is now
        t = streamer.program_time_s()
        present = {m: program.current_a(m, t) for m in program.to_current_a}
    else:
        present = dict(executor.motor_current_a)
    if not streamer.running or all(abs(v) < 1e-12 for v in present.values()):
        return
    _, kd = executor.gains("hold")
    zero = dict.fromkeys(present, 0.0)
    streamer.set_program(CurrentRamp(present, zero, GRACEFUL_RAMP_S, executor.motors, kd))
    streamer.wait_program_done()
    executor.motor_current_a = dict(zero)

"""The command streamer: one thread sending every motor its setpoint at the control rate.

Motors must hear from the host continuously (the V3 firmware may stop on a silent bus, and the
twin answers only commands), so commands stream during prompts, scale reads and holds alike.
Steps only swap the program. Any fault (no reply, a limit, an error code, the foot-force
ceiling) stops the stream at once and makes every motor safe before the step hears of it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from benchrig.devices import Ak60Motor, MotorState
from benchrig.devices.callbacks import call_quietly
from benchrig.devices.timing import sleep_until
from benchrig.errors import BenchrigError, DeviceError, DeviceTimeout, FaultError, LimitError
from benchrig.runner.programs import Limp, Program
from benchrig.runner.safe_state import make_motors_safe

log = logging.getLogger(__name__)

#: After a host stall a program's clock advances at most this many periods in one cycle.
MAX_STEP_PERIODS = 3.0
#: Check the live interlocks (foot force) every this many cycles, to keep the loop light.
INTERLOCK_EVERY = 10


class Streamer:
    """Streams ``program`` to the motors at ``rate_hz`` on a background thread."""

    def __init__(
        self,
        motors: dict[str, Ak60Motor],
        rate_hz: float,
        interlock: Callable[[dict[str, MotorState]], None] | None = None,
        missed_replies_max: int = 5,
        on_event: Callable[[str, str], None] | None = None,
    ) -> None:
        self.motors = motors
        self.period_s = 1.0 / rate_hz
        self.interlock = interlock
        self._lock = threading.Lock()
        self._program: Program = Limp()
        self._program_clock_s = 0.0  # program time: advances at most MAX_STEP_PERIODS a cycle
        self._last_tick = time.perf_counter()
        self._program_serial = 0
        self._stop = threading.Event()
        self._stopped = threading.Event()
        self.fault: BaseException | None = None
        self.cycles = 0
        self.late_cycles = 0
        self.states: dict[str, MotorState] = {}
        self.missed_replies_max = missed_replies_max
        self.missed = dict.fromkeys(motors, 0)
        self.missed_total = dict.fromkeys(motors, 0)
        self._on_event = on_event
        self._thread = threading.Thread(target=self._run, name="benchrig-streamer", daemon=True)

    # -- control from the step thread -------------------------------------------------------------

    def start(self) -> None:
        """Start streaming (the current program: limp until a step sets one)."""
        self._thread.start()

    def set_program(self, program: Program) -> int:
        """Switch to ``program`` from now on; returns its serial for ``program_time_s``."""
        with self._lock:
            self._program = program
            self._program_clock_s = 0.0
            self._last_tick = time.perf_counter()
            self._program_serial += 1
            return self._program_serial

    def program_time_s(self) -> float:
        """Program time of the present program (s): wall time, except that a host stall does
        not make a trajectory jump ahead (each cycle advances at most a few periods)."""
        with self._lock:
            return self._program_clock_s

    def current_program(self) -> Program:
        """The program being streamed."""
        with self._lock:
            return self._program

    def check(self) -> None:
        """Raise the streamer's fault in the calling thread, if there is one."""
        if self.fault is not None:
            if isinstance(self.fault, BenchrigError):
                raise self.fault
            raise FaultError(f"command stream failed: {self.fault!r}") from self.fault

    def wait(self, seconds: float) -> None:
        """Sleep ``seconds`` while the stream runs, raising at once if it faults."""
        deadline = time.monotonic() + seconds
        while True:
            self.check()
            if self._stopped.is_set():
                raise FaultError("the command stream stopped")
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            self._stopped.wait(min(remaining, 0.02))

    def wait_program_done(self, margin_s: float = 0.0) -> None:
        """Wait until the present program has run its duration (plus ``margin_s``)."""
        while True:
            remaining = self.current_program().duration_s + margin_s - self.program_time_s()
            if remaining <= 0:
                break
            self.wait(min(remaining, 0.05) + 0.001)
        self.check()

    def stop(self, timeout_s: float = 1.0) -> None:
        """Stop the thread (the caller then makes the motors safe); safe to call twice."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                log.error("command streamer did not stop within %.1f s", timeout_s)

    @property
    def running(self) -> bool:
        """True while the thread streams."""
        return self._thread.is_alive() and not self._stopped.is_set()

    # -- the loop -------------------------------------------------------------------------------

    def _run(self) -> None:
        next_tick = time.perf_counter()
        try:
            while not self._stop.is_set():
                self._cycle()
                self.cycles += 1
                next_tick += self.period_s
                late = sleep_until(next_tick)
                if late > self.period_s:  # fell behind: count it, do not try to catch up
                    self.late_cycles += 1
                    next_tick = time.perf_counter()
        except BaseException as err:
            self.fault = (
                err
                if isinstance(err, BenchrigError)
                else DeviceError(f"command stream failed: {err!r}")
            )
            log.info("command stream stopped: %s", self.fault)  # the run reports it once
            verified = self._make_safe()
            self._event(
                "error",
                f"command stream stopped: {self.fault}; "
                + (
                    "every motor was sent its safe sequence" if verified else "SAFE SEQUENCE FAILED"
                ),
            )
        finally:
            self._stopped.set()

    def _event(self, level: str, message: str) -> None:
        """Tell the run's log; a failing sink must not stop the stream's own cleanup."""
        call_quietly(self._on_event, level, message, what="the streamer's event callback")

    def _cycle(self) -> None:
        with self._lock:
            now = time.perf_counter()
            self._program_clock_s += min(now - self._last_tick, MAX_STEP_PERIODS * self.period_s)
            self._last_tick = now
            program, t = self._program, self._program_clock_s
        tickets: dict[str, int] = {}
        for name, motor in self.motors.items():
            setpoint = program.setpoint(name, t)
            tickets[name] = motor.send_command(
                setpoint.command, kind=setpoint.kind, current_a=setpoint.current_a
            )
        for name, motor in self.motors.items():
            try:
                self.states[name] = motor.wait_reply(tickets[name])
            except DeviceTimeout as err:
                self._missed(name, err)
                continue
            self.missed[name] = 0
        if self.interlock is not None and self.cycles % INTERLOCK_EVERY == 0:
            self.interlock(self.states)

    def _missed(self, name: str, err: DeviceTimeout) -> None:
        """One command without a reply: tolerated (the host may have stalled), counted and
        logged; ``missed_replies_max`` in a row means the motor stopped answering."""
        self.missed[name] += 1
        self.missed_total[name] += 1
        if self.missed[name] >= self.missed_replies_max:
            motor = self.motors[name]
            age = motor.reply_age_s()
            since = "it never answered" if age is None else f"last reply {age:.3f} s ago"
            raise DeviceTimeout(
                f"motor {name} (CAN ID {motor.motor_id}, {motor.protocol}) stopped answering: "
                f"{self.missed[name]} commands in a row got no reply within "
                f"{motor.reply_timeout_s * 1000:.0f} ms ({since}); check power, wiring, CAN ID, "
                "bitrate and the protocol variant"
            ) from err
        if self.missed[name] == 1:
            self._event("warning", f"motor {name}: a command got no reply in time ({err})")

    def _make_safe(self) -> bool:
        """At once, on this thread: every motor's safe sequence, retried, not waited for (the
        runner verifies it again at the end of the run); True if verified for every motor."""
        report = make_motors_safe(self.motors, ack_timeout_s=None)
        if not report.verified:
            log.critical("%s", report.summary())
        return report.verified


def check_limit(condition: bool, message: str) -> None:
    """Raise a ``LimitError`` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise LimitError(message)

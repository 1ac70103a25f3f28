"""The command streamer: one thread sending every motor its setpoint at the control rate.

Motors must hear from the host continuously (the V3 firmware may stop on a silent bus, and the
twin answers only commands), so commands stream during prompts, scale reads and holds alike.
Steps only swap the program. Any fault (no reply, a limit, an error code, the foot-force
ceiling) stops the stream at once and makes every motor safe before the step hears of it.

The loop never blocks on the receive side, and at its slot it only sends: every motor's
command was checked and encoded before the slot, so the frames go out on the timer's beat. The
thread then sleeps; replies queue on the bus meanwhile. In the stretch before the next slot that
the Pacer would otherwise spin, the thread first collects the replies routed so far (a latched
fault is raised before anything more is sent; silence as long as ``missed_replies_max`` reply
timeouts is a motor that stopped answering) and prepares the slot's commands from the program at
that slot's time; then it reads and routes the replies that came, while there is time (it takes
the bus's receive side over while it runs, so no receive thread wakes per frame to contend for
the GIL; a fault a reply latches still stops the slot's send); then it logs the cycle's commands
(``record_later``, stamped with their send time). What the stretch had no time for is done just
after the slot. So the period is the timer's, not the timer's plus the round trip, the encoding
or the routing, and while the thread waits for its slot the recorder and the views have the GIL.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections import deque
from collections.abc import Callable

from benchrig.devices import Ak60Motor, MotorState, PreparedCommand
from benchrig.devices.callbacks import call_quietly
from benchrig.devices.canbus import CanDispatcher
from benchrig.devices.timing import Pacer
from benchrig.errors import BenchrigError, DeviceError, DeviceTimeout, FaultError, LimitError
from benchrig.runner.programs import Limp, Program
from benchrig.runner.safe_state import make_motors_safe

log = logging.getLogger(__name__)

#: After a host stall a program's clock advances at most this many periods in one cycle.
MAX_STEP_PERIODS = 3.0
#: Check the live interlocks (foot force) every this many cycles, to keep the loop light.
INTERLOCK_EVERY = 10
#: Times that differ by less than this are the same instant (sums of floats round).
_CLOCK_TOLERANCE_S = 1e-9
#: Frames are routed in the stretch before a slot until this long before it (about the time
#: one frame takes to route); a reply still to come is waited for until then (then spun).
ROUTE_MARGIN_S = 0.0001
#: The cycle's commands are logged before the slot only if this long is left (else after it).
RECORD_BUDGET_S = 0.00005
#: While streaming, a thread waiting for the GIL gets it within this long (Python's default,
#: 5 ms, would let a busy recorder or view thread delay a cycle by five periods at 1 kHz).
SWITCH_INTERVAL_S = 0.0005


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
        self.pacer = Pacer(self.period_s)
        self.states: dict[str, MotorState] = {}
        self.missed_replies_max = missed_replies_max
        self.missed = dict.fromkeys(motors, 0)
        self.missed_total = dict.fromkeys(motors, 0)
        #: Per motor: (ticket, monotonic send time) of each command not answered yet.
        self._unanswered: dict[str, deque[tuple[int, float]]] = {m: deque() for m in motors}
        #: Per motor: when the next missed reply may be counted (None: a reply timeout after
        #: the oldest command still unanswered).
        self._next_miss_s: dict[str, float | None] = dict.fromkeys(motors)
        self._on_event = on_event
        #: The buses whose receive side this loop reads itself while it runs.
        self._receivers: tuple[CanDispatcher, ...] = ()
        #: The commands prepared for the next slot, and the serial of the program they are of.
        self._batch: list[tuple[str, Ak60Motor, PreparedCommand]] = []
        self._batch_serial = -1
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
                self._release_receive()  # the safe state's replies must be read all the same

    @property
    def running(self) -> bool:
        """True while the thread streams."""
        return self._thread.is_alive() and not self._stopped.is_set()

    # -- the loop -------------------------------------------------------------------------------

    @property
    def late_cycles(self) -> int:
        """Cycles that started more than a period late (a stall; the slots gone are skipped)."""
        return self.pacer.late_cycles

    def _run(self) -> None:
        pacer = self.pacer
        switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(min(switch_interval, SWITCH_INTERVAL_S))
        self.states = {n: m.state for n, m in self.motors.items() if m.state is not None}
        try:
            self._take_receive()
            self._prepare(time.perf_counter())
            while not self._stop.is_set():
                self._send_prepared()
                self._poll()  # what the last stretch had no time for (normally nothing)
                self._record_sent()
                self.cycles += 1
                pacer.wait(self._between_slots)
        except BaseException as err:
            call_quietly(self._record_sent, what="logging the last commands sent")
            self.fault = (
                err
                if isinstance(err, BenchrigError)
                else DeviceError(f"command stream failed: {err!r}")
            )
            log.info("command stream stopped: %s", self.fault)  # the run reports it once
            self._release_receive()  # the replies to the safe sequence are read as before
            verified = self._make_safe()
            self._event(
                "error",
                f"command stream stopped: {self.fault}; "
                + (
                    "every motor was sent its safe sequence" if verified else "SAFE SEQUENCE FAILED"
                ),
            )
        finally:
            call_quietly(self._record_sent, what="logging the last commands sent")
            self._release_receive()
            sys.setswitchinterval(switch_interval)
            self._stopped.set()

    def _take_receive(self) -> None:
        """Read the motors' buses from this thread from now on (each bus once)."""
        buses = {id(m.dispatcher): m.dispatcher for m in self.motors.values()}
        for dispatcher in buses.values():
            if dispatcher.take_receive():
                self._receivers = (*self._receivers, dispatcher)

    def _release_receive(self) -> None:
        """Hand the buses back to their receive threads (safe to call twice)."""
        receivers, self._receivers = self._receivers, ()
        for dispatcher in receivers:
            dispatcher.give_back_receive()

    def _event(self, level: str, message: str) -> None:
        """Tell the run's log; a failing sink must not stop the stream's own cleanup."""
        call_quietly(self._on_event, level, message, what="the streamer's event callback")

    def _between_slots(self, deadline_s: float) -> None:
        """The work of a cycle, done in the stretch before the slot at ``deadline_s`` that the
        Pacer would otherwise spin: first the slot's commands, checked and encoded from the
        replies routed so far, then the replies that came since, routed while there is time
        (a fault one of them latches still stops the slot's send), then the cycle's commands
        logged. At the slot only the frames go out; what the stretch had no time for is done
        just after it."""
        self._prepare(deadline_s)
        self._poll(deadline_s - ROUTE_MARGIN_S)
        if time.perf_counter() < deadline_s - RECORD_BUDGET_S:
            self._record_sent()  # else just after the slot: the log can wait, the slot cannot

    def _poll(self, until_s: float | None = None) -> None:
        """Read and route the frames that came (the replies to the last commands). With
        ``until_s`` (``perf_counter`` time), one frame at a time while it is earlier, and a
        reply still to come is waited for on the bus until then, with the GIL free (the
        motors' side may need it to answer); the rest waits for the next look."""
        if until_s is None:
            for dispatcher in self._receivers:
                dispatcher.poll()
            return
        for dispatcher in self._receivers:
            while time.perf_counter() < until_s and dispatcher.poll(max_frames=1):
                pass
        while (waiting := self._awaited()) is not None:
            wait_s = until_s - time.perf_counter()
            if wait_s <= 0 or waiting.poll(wait_s, max_frames=1) == 0:
                break

    def _record_sent(self) -> None:
        """Log this cycle's commands (sent with ``record_later``: in the stretch before the
        slot that would be spun anyway, not between the slot and the frames)."""
        for motor in self.motors.values():
            motor.record_sent()

    def _awaited(self) -> CanDispatcher | None:
        """The bus of a motor with a command not answered yet (None: every reply is in)."""
        for name, motor in self.motors.items():
            waiting = self._unanswered[name]
            if waiting and waiting[-1][0] >= motor.replies_received:
                return motor.dispatcher if motor.dispatcher in self._receivers else None
        return None

    def _prepare(self, slot_s: float) -> None:
        """The commands for the slot at ``slot_s`` (``perf_counter`` time), checked and encoded:
        the replies so far collected first (a latched fault or a silent motor raises here,
        before anything more is sent), then the program's setpoints at its time for that slot,
        and every ``INTERLOCK_EVERY`` cycles the live interlocks."""
        with self._lock:
            step_s = min(max(slot_s - self._last_tick, 0.0), MAX_STEP_PERIODS * self.period_s)
            self._program_clock_s += step_s
            self._last_tick = slot_s
            program, t, serial = self._program, self._program_clock_s, self._program_serial
        now_s = time.monotonic()
        for name, motor in self.motors.items():
            self._collect(name, motor, now_s)
        batch: list[tuple[str, Ak60Motor, PreparedCommand]] = []
        for name, motor in self.motors.items():
            setpoint = program.setpoint(name, t)
            prepared = motor.prepare_command(
                setpoint.command, kind=setpoint.kind, current_a=setpoint.current_a
            )
            batch.append((name, motor, prepared))
        self._batch, self._batch_serial = batch, serial
        if self.interlock is not None and self.cycles % INTERLOCK_EVERY == 0:
            self.interlock(self.states)

    def _send_prepared(self) -> None:
        """At the slot: send every motor the command prepared for it (a program set since it
        was prepared is prepared now, so a step's new program goes out at the next slot)."""
        if self._batch_serial != self._program_serial:
            self._prepare(time.perf_counter())
        sent_s = time.monotonic()
        for name, motor, prepared in self._batch:
            ticket = motor.send_prepared(prepared, record_later=True)
            self._unanswered[name].append((ticket, sent_s))

    def _collect(self, name: str, motor: Ak60Motor, now_s: float) -> None:
        """The replies that came since the last cycle: a latched fault is raised at once; a
        reply answers every command sent before it. A missed reply is counted once the oldest
        command still unanswered is a reply timeout old, and each further one a whole reply
        timeout after the last, seen by this loop: a host stall (replies waiting to be read)
        counts one, as a motor's own wait would, however long the stall."""
        fault = motor.fault
        if fault is not None:
            raise fault
        waiting = self._unanswered[name]
        replies = motor.replies_received
        answered = False
        while waiting and waiting[0][0] < replies:
            waiting.popleft()
            answered = True
        if answered:
            state = motor.state
            if state is not None:
                self.states[name] = state
            self.missed[name] = 0
            self._next_miss_s[name] = None
        if not waiting:
            return
        due = self._next_miss_s[name]
        if due is None:
            due = self._next_miss_s[name] = waiting[0][1] + motor.reply_timeout_s
        if now_s >= due - _CLOCK_TOLERANCE_S:  # a whole timeout, up to float rounding
            self._next_miss_s[name] = now_s + motor.reply_timeout_s
            self._missed(name, _no_reply(motor, now_s - waiting[0][1]))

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


def _no_reply(motor: Ak60Motor, silent_s: float) -> DeviceTimeout:
    """What a command without a reply in time means, as the motor's own wait would say it."""
    age = motor.reply_age_s()
    since = "never answered" if age is None else f"last reply {age:.3f} s ago"
    return DeviceTimeout(
        f"motor {motor.name} (CAN ID {motor.motor_id}, {motor.protocol}) did not answer a "
        f"command within {motor.reply_timeout_s * 1000:.0f} ms ({since}, no reply for "
        f"{silent_s * 1000:.0f} ms)"
    )


def check_limit(condition: bool, message: str) -> None:
    """Raise a ``LimitError`` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise LimitError(message)

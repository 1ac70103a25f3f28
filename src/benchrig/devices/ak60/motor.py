"""An AK60-6 in MIT mode on a shared CAN bus: commands, replies, limits and timeouts.

The public methods check limits and units, send through the bus's :class:`CanDispatcher` and
wait for the reply (the motors answer once per command, query mode); the listener keeps the
latest state. Measured faults (error byte, temperature, current, position window, a position
that jumps further than the motor can turn, a command another node sent it) are latched and
raised by the next call. :meth:`Ak60Motor.make_safe` sends the safe sequence whatever state the
driver or the receive side is in, retries it past the bus wrapper, and says what it achieved.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, NoReturn

import can

from benchrig.devices.ak60.codec import ZERO_COMMAND, MitCommand, MotorReply, codec_for
from benchrig.devices.ak60.frames import (
    COMMAND,
    ENTER,
    EXIT,
    ORIGIN,
    REPLY,
    SERVO,
    ZERO,
    FrameClass,
    describe_frame,
)
from benchrig.devices.ak60.ranges import (
    DEFAULT_MODEL,
    DEFAULT_PROTOCOL,
    MIT_LEGACY,
    MitRanges,
    ranges_for,
)
from benchrig.devices.callbacks import call_quietly
from benchrig.devices.canbus import CanDispatcher
from benchrig.errors import BenchrigError, DeviceError, DeviceTimeout, LimitError, RigError

log = logging.getLogger(__name__)

#: Output-side torque constant of the AK60-6 KV80, N·m/A. The ratings give 3 N·m / 3.8 A = 0.79
#: (rated) and 9 / 11.2 = 0.80 (peak). The 0.068 N·m/A often copied from TMotorCANControl is
#: 1/Kv of a ~KV140 motor on the rotor side, without the 6:1 gear: using it would over-state
#: the current for a torque about 11-fold.
DEFAULT_TORQUE_CONSTANT_NM_PER_A = 0.78
#: Position continuity: replies may be delivered bunched (USB adapters batch frames), so the
#: time a jump is allowed for is the time since the last reply plus this slack.
CONTINUITY_SLACK_S = 0.005
#: ... and a jump may exceed the distance by this many position quanta (V3: 0.1° each).
CONTINUITY_QUANTA = 2.0
#: A send waits at most this long for another sender to the same motor (a stuck one).
SEND_LOCK_TIMEOUT_S = 0.1
#: Foreign frames logged as events, per motor (the rest are only counted).
FOREIGN_EVENTS_MAX = 5
#: What a command another node sent to one of our motors does, by frame kind.
_FOREIGN_WHAT: dict[str, str] = {
    COMMAND: "a MIT command",
    ENTER: "an enter-motor-mode frame",
    EXIT: "an exit-motor-mode frame",
    ZERO: "a set-zero frame (the motor re-zeroes)",
    ORIGIN: "a set-origin frame (the motor re-zeroes)",
    SERVO: "a servo-mode frame (the motor leaves MIT mode)",
}


@dataclass(frozen=True)
class MotorLimits:
    """Per-motor limits from the rig file; None means unlimited (the packing range still holds).

    Commands above a limit are refused before a frame is sent; measured values beyond a limit
    (with ``measured_tolerance`` headroom for current, for quantisation and transients) latch
    a fault.
    """

    current_a: float | None = None
    torque_nm: float | None = None
    position_rad: tuple[float, float] | None = None
    temperature_c: float | None = None
    measured_tolerance: float = 0.1
    #: The fastest the motor can turn (rad/s), for the position-continuity check; None: the
    #: velocity range of its MIT variant (AK60-6: 60 rad/s V3, 45 rad/s legacy).
    velocity_rad_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("current_a", "torque_nm", "temperature_c", "velocity_rad_s"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise RigError(f"motor limit {name} must be > 0, got {value!r}")
        if self.position_rad is not None and not self.position_rad[0] < self.position_rad[1]:
            raise RigError(f"motor position window {self.position_rad} is empty")


@dataclass(frozen=True)
class MotorState:
    """The latest reply of a motor in SI units; current and torque related by the rig's Kt."""

    name: str
    motor_id: int
    position_rad: float
    velocity_rad_s: float
    current_a: float
    torque_nm: float
    temperature_c: float | None
    error: int
    error_name: str
    timestamp: float  # s, the interface's receive time
    received_monotonic_s: float
    seq: int


class PreparedCommand(NamedTuple):
    """One MIT command checked against the limits and encoded, not sent yet: its frame, what
    kind of command it is (``mit``, ``current``), the command and the current it stands for."""

    frame: can.Message
    kind: str
    command: MitCommand
    current_a: float | None


@dataclass(frozen=True)
class MotorCommand:
    """A command as sent (for the log): MIT fields, and ``current_a`` when it was a current."""

    name: str
    motor_id: int
    kind: str  # mit | torque | current | hold | enable | disable | zero
    position_rad: float
    velocity_rad_s: float
    kp: float
    kd: float
    torque_nm: float
    current_a: float | None
    timestamp: float


@dataclass(frozen=True)
class SafeState:
    """What the safe sequence of one motor achieved: ``verified`` when the last frames sent to
    it are the variant's safe sequence (V3 zero torque; legacy zero, then exit motor mode)."""

    name: str
    motor_id: int
    protocol: str
    verified: bool
    last_frames: tuple[str, ...]  # the last frames sent to the motor, oldest first
    path: str  # "bus", "raw bus" or "none" (nothing could be sent)
    attempts: int
    errors: tuple[str, ...] = ()
    acknowledged: bool | None = None  # a reply came after the sequence (None: not waited for)
    current_a: float | None = None  # the current that reply reported

    def describe(self) -> str:
        """One line for the log and the console."""
        last = self.last_frames[-1] if self.last_frames else "nothing"
        if self.verified:
            how = "" if self.path == "bus" else f" (via the {self.path}, try {self.attempts})"
            ack = ""
            if self.acknowledged and self.current_a is not None:
                ack = f"; it answered at {self.current_a:.2f} A"
            elif self.acknowledged is False:
                ack = "; no reply to it"
            return f"motor {self.name}: safe, last frame sent {last}{how}{ack}"
        why = "; ".join(dict.fromkeys(e.split(": ", 1)[-1] for e in self.errors))
        return (
            f"motor {self.name} (CAN ID {self.motor_id}, {self.protocol}): safe sequence not "
            f"sent in {self.attempts} tries ({why or 'another frame went out after it'}); "
            f"last frame sent {last}"
        )


class Ak60Motor:
    """One AK60-6 (either MIT variant) on a ``can.BusABC`` shared with other motors."""

    def __init__(
        self,
        bus: can.BusABC | CanDispatcher,
        motor_id: int,
        *,
        name: str | None = None,
        protocol: str = DEFAULT_PROTOCOL,
        model: str = DEFAULT_MODEL,
        ranges: MitRanges | None = None,
        limits: MotorLimits | None = None,
        torque_constant_nm_per_a: float = DEFAULT_TORQUE_CONSTANT_NM_PER_A,
        reply_timeout_s: float = 0.05,
        zero_settle_s: float | None = None,
        on_state: Callable[[MotorState], None] | None = None,
        on_command: Callable[[MotorCommand], None] | None = None,
        on_event: Callable[[str, str], None] | None = None,
    ) -> None:
        if not torque_constant_nm_per_a > 0:
            raise RigError(f"torque constant must be > 0 N·m/A, got {torque_constant_nm_per_a}")
        self.name = name or f"motor{motor_id}"
        self.motor_id = motor_id
        self.protocol = protocol
        self.codec = codec_for(
            protocol, ranges if ranges is not None else ranges_for(model, protocol)
        )
        self.ranges = self.codec.ranges
        self.limits = limits or MotorLimits()
        self.torque_constant_nm_per_a = torque_constant_nm_per_a
        self.reply_timeout_s = reply_timeout_s
        self.zero_settle_s = (
            zero_settle_s if zero_settle_s is not None else (1.0 if protocol == MIT_LEGACY else 0.0)
        )
        self.on_state = on_state
        self.on_command = on_command
        #: ``on_event(level, message)``: faults found in received frames, for the run's log.
        self.on_event = on_event
        self._cond = threading.Condition()
        self._state: MotorState | None = None
        self._seq = 0
        self._fault: BenchrigError | None = None
        self._enabled = False
        self._safed = False  # after the safe sequence no command goes out until enable()
        self._closed = False
        self._jump_expected = False  # our own set-zero: the next reply may jump
        self._foreign_frames = 0  # commands to this motor that another node sent
        self._tx_order = threading.Lock()  # one sender at a time: the bus order of _sent
        self._sent_lock = threading.Lock()
        self._sent: deque[can.Message] = deque(maxlen=4)
        #: Commands sent with ``record_later`` and not logged yet, oldest first.
        self._unrecorded: deque[PreparedCommand] = deque()
        self._order_known = True  # False after a safe frame went out past a stuck sender
        speed = self.limits.velocity_rad_s
        self._max_speed_rad_s = speed if speed is not None else self.ranges.v_max_rad_s
        step = math.radians(0.1) if protocol != MIT_LEGACY else self.codec.quanta()["position_rad"]
        self._position_tolerance_rad = CONTINUITY_QUANTA * step
        self._dispatcher = CanDispatcher.acquire(bus)
        try:
            self._dispatcher.add_motor(protocol, self.codec.classify, motor_id, self._on_frame)
        except BaseException:
            self._dispatcher.release()
            raise

    def __repr__(self) -> str:
        return f"Ak60Motor({self.name!r}, id={self.motor_id}, {self.protocol})"

    def __enter__(self) -> Ak60Motor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- state --------------------------------------------------------------------------
    @property
    def state(self) -> MotorState | None:
        """The latest reply (None before the first)."""
        with self._cond:
            return self._state

    @property
    def enabled(self) -> bool:
        """True between :meth:`enable` and :meth:`disable`."""
        return self._enabled

    @property
    def fault(self) -> BenchrigError | None:
        """The latched fault, if any."""
        return self._fault

    def clear_fault(self) -> None:
        """Forget a latched fault (after the operator dealt with it)."""
        self._fault = None

    @property
    def dispatcher(self) -> CanDispatcher:
        """The receive side of this motor's bus (a control loop may read it itself)."""
        return self._dispatcher

    @property
    def replies_received(self) -> int:
        """Replies received so far: a command sent with ticket ``t`` is answered once this
        exceeds ``t`` (the motors answer once per command)."""
        return self._seq

    def reply_age_s(self) -> float | None:
        """Seconds since the last reply (None before the first)."""
        state = self.state
        return None if state is None else time.monotonic() - state.received_monotonic_s

    # ---- commands -----------------------------------------------------------------------
    def enable(self) -> MotorState:
        """Take MIT control without a kick (legacy: zero command, then enter FC; V3: the
        zero-torque frame) and wait for the reply."""
        self._check_usable()
        frames = self.codec.enable_frames(self.motor_id)
        ticket = self._seq_now()
        self._safed = False
        for frame in frames:
            self._send(frame, "enable", ZERO_COMMAND, None)
        self._enabled = True
        return self.wait_reply(ticket, what="enable", count=len(frames))

    def disable(self, *, wait: bool = False) -> MotorState | None:
        """Leave the motor safe: V3 zero-torque frame (limp), legacy zero command then exit
        (FD). Sent even when a fault is latched (``DeviceError`` if the bus refuses it); waits
        for a reply only if ``wait``. Commands are refused from now until :meth:`enable`."""
        if self._closed:
            return None
        ticket = self._seq_now()
        frames = self.codec.disable_frames(self.motor_id)
        self._safed = True
        for frame in frames:
            self._send(frame, "disable", ZERO_COMMAND, None)
        self._enabled = False
        if not wait:
            return None
        return self.wait_reply(ticket, what="disable", raise_fault=False, count=len(frames))

    def make_safe(self, *, attempts: int = 3, ack_timeout_s: float | None = None) -> SafeState:
        """Send the safe sequence (V3 zero torque; legacy zero, then exit) whatever the driver
        or the receive side is doing, and verify it (see :func:`make_safe_together`)."""
        return make_safe_together([self], attempts=attempts, ack_timeout_s=ack_timeout_s)[0]

    def try_safe_sequence(self, attempt: int) -> str | None:
        """One try of the safe sequence: through the bus wrapper on the first, straight to the
        interface after. None when the frames went out and are the last sent to the motor,
        else what went wrong. Never raises; commands are refused from now until enable()."""
        self._safed = True
        self._enabled = False
        raw = attempt > 1
        try:
            for frame in self.codec.disable_frames(self.motor_id):
                self._send(frame, "disable", ZERO_COMMAND, None, raw=raw, safe=True)
        except Exception as err:  # any failure of the bus: the caller tries again
            return f"try {attempt} ({'raw bus' if raw else 'bus'}): {err}"
        if not self._verified():
            return f"try {attempt}: another sender to the motor may have sent after it"
        return None

    def _verified(self) -> bool:
        """The last frames sent are the safe sequence, in an order that is known."""
        with self._sent_lock:
            sent, known = list(self._sent), self._order_known
        return known and self.codec.is_safe_sequence(self.motor_id, sent)

    def safe_state(
        self, attempts: int, errors: list[str], ticket: int, ack_timeout_s: float | None
    ) -> SafeState:
        """What the tries achieved: verified from the frames last sent, and (with
        ``ack_timeout_s``) whether the motor answered the sequence (a silent motor cannot:
        that does not fail the check)."""
        verified = self._verified()
        acknowledged: bool | None = None
        current: float | None = None
        if verified and ack_timeout_s is not None:
            count = len(self.codec.disable_frames(self.motor_id))
            try:
                state = self.wait_reply(
                    ticket, ack_timeout_s, what="safe state", raise_fault=False, count=count
                )
            except DeviceTimeout:
                acknowledged = False
            else:
                acknowledged, current = True, state.current_a
        path = "none"
        if verified:
            path = "bus" if not errors or attempts == 1 else "raw bus"
        result = SafeState(
            name=self.name,
            motor_id=self.motor_id,
            protocol=self.protocol,
            verified=verified,
            last_frames=tuple(describe_frame(f) for f in self.last_frames_sent()),
            path=path,
            attempts=attempts,
            errors=tuple(errors),
            acknowledged=acknowledged,
            current_a=current,
        )
        if not verified:
            log.critical("%s", result.describe())
        elif errors:
            log.error("%s", result.describe())
        return result

    def last_frames_sent(self) -> list[can.Message]:
        """The last few frames that reached the bus for this motor, oldest first."""
        with self._sent_lock:
            return list(self._sent)

    def set_zero(self, *, permanent: bool = False) -> MotorState:
        """Make the present position zero (legacy FE, V3 set-origin mode 5), let the firmware
        settle (legacy control pauses ~0.5 s: 1 s by default), then ping with a zero command
        and return the new state."""
        self._check_usable()
        self._jump_expected = True  # replies until the ping's read near zero: not a fault
        try:
            self._send(self.codec.zero_frame(self.motor_id, permanent), "zero", ZERO_COMMAND, None)
            if self.zero_settle_s > 0:
                time.sleep(self.zero_settle_s)
            return self.wait_reply(self.send_command(ZERO_COMMAND, kind="zero"), what="zero")
        finally:
            self._jump_expected = False

    def send_command(
        self,
        cmd: MitCommand,
        *,
        kind: str = "mit",
        current_a: float | None = None,
        record_later: bool = False,
    ) -> int:
        """Check limits, send one MIT command, return the ticket for :meth:`wait_reply`. With
        ``record_later`` the command is logged (with its send time) at the next
        :meth:`record_sent`, or before any command logged at once: a control loop logs in the
        slack before its next slot, not between its slot and its frames."""
        prepared = self.prepare_command(cmd, kind=kind, current_a=current_a)
        return self.send_prepared(prepared, record_later=record_later)

    def prepare_command(
        self, cmd: MitCommand, *, kind: str = "mit", current_a: float | None = None
    ) -> PreparedCommand:
        """Check limits and encode one MIT command, for :meth:`send_prepared` to send: a control
        loop does this in the slack before its slot, so that at the slot only frames go out."""
        self._check_usable()
        self._check_command(cmd, current_a)
        return PreparedCommand(self.codec.encode_command(self.motor_id, cmd), kind, cmd, current_a)

    def send_prepared(self, prepared: PreparedCommand, *, record_later: bool = False) -> int:
        """Send a command :meth:`prepare_command` checked and encoded (once: the frame takes its
        send time); the ticket for :meth:`wait_reply`. A fault latched since is raised, and a
        motor made safe or closed since refuses it, as :meth:`send_command` would."""
        self._check_usable()
        ticket = self._seq_now()
        self._send(
            prepared.frame,
            prepared.kind,
            prepared.command,
            prepared.current_a,
            record=not record_later,
        )
        if record_later:
            self._unrecorded.append(prepared)
        return ticket

    def record_sent(self) -> None:
        """Log the commands sent with ``record_later`` that are not logged yet, oldest first
        (from any thread: each is logged once)."""
        unrecorded = self._unrecorded
        while unrecorded:
            try:
                sent = unrecorded.popleft()
            except IndexError:  # another thread logged the last one meanwhile
                return
            self._record_command(sent.frame, sent.kind, sent.command, sent.current_a)

    def wait_reply(
        self,
        ticket: int,
        timeout_s: float | None = None,
        *,
        what: str = "command",
        raise_fault: bool = True,
        count: int = 1,
    ) -> MotorState:
        """The state once ``count`` replies newer than ``ticket`` came (one per frame sent);
        ``DeviceTimeout`` if they do not come in time. With ``raise_fault`` a fault latched
        meanwhile is raised at once (a foreign command may also silence the motor)."""
        timeout = self.reply_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + timeout
        target = ticket + count
        with self._cond:
            while self._seq < target and not (raise_fault and self._fault is not None):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                self._cond.wait(remaining)
            state, fresh = self._state, self._seq >= target
        if raise_fault:
            self._raise_fault()
        if not fresh or state is None:
            age = self.reply_age_s()
            since = "never answered" if age is None else f"last reply {age:.3f} s ago"
            raise DeviceTimeout(
                f"motor {self.name} (CAN ID {self.motor_id}, {self.protocol}) did not answer "
                f"the {what} within {timeout * 1000:.0f} ms ({since}); check power, wiring, "
                "CAN ID, bitrate and the protocol variant (mit-v3 vs mit-legacy)"
            )
        return state

    def command(
        self,
        position_rad: float = 0.0,
        velocity_rad_s: float = 0.0,
        kp: float = 0.0,
        kd: float = 0.0,
        torque_nm: float = 0.0,
        *,
        wait: bool = True,
        kind: str = "mit",
    ) -> MotorState | None:
        """One MIT command; with ``wait`` the reply state (``DeviceTimeout`` if none)."""
        cmd = MitCommand(position_rad, velocity_rad_s, kp, kd, torque_nm)
        ticket = self.send_command(cmd, kind=kind)
        return self.wait_reply(ticket) if wait else None

    def torque(self, torque_nm: float, *, wait: bool = True) -> MotorState | None:
        """Pure torque (kp = kd = 0)."""
        return self.command(torque_nm=torque_nm, wait=wait, kind="torque")

    def current(self, current_a: float, *, wait: bool = True) -> MotorState | None:
        """A current, sent as the torque ``current_a * Kt`` of the rig's torque constant."""
        cmd = MitCommand(torque_nm=current_a * self.torque_constant_nm_per_a)
        ticket = self.send_command(cmd, kind="current", current_a=current_a)
        return self.wait_reply(ticket) if wait else None

    def hold(self, kp: float = 20.0, kd: float = 0.5, *, wait: bool = True) -> MotorState | None:
        """Hold the last reported position with a spring ``kp`` and damper ``kd``."""
        state = self.state
        if state is None:
            raise DeviceError(f"motor {self.name}: no state to hold yet (enable it first)")
        return self.command(state.position_rad, 0.0, kp, kd, 0.0, wait=wait, kind="hold")

    # ---- lifetime -----------------------------------------------------------------------
    def close(self) -> None:
        """Disable if enabled, detach from the bus (safe to call twice). A failed disable is
        logged and re-raised after detaching."""
        if self._closed:
            return
        self.record_sent()
        error: BaseException | None = None
        if self._enabled:
            try:
                self.disable()
            except BenchrigError as err:
                log.error("motor %s: disable on close failed: %s", self.name, err)
                error = err
        self._closed = True
        self._dispatcher.remove_motor(self.protocol, self.motor_id)
        self._dispatcher.release()
        if error is not None:
            raise error

    # ---- internals ----------------------------------------------------------------------
    def _seq_now(self) -> int:
        with self._cond:
            return self._seq

    def _check_usable(self) -> None:
        if self._closed:
            raise DeviceError(f"motor {self.name} is closed")
        self._raise_fault()
        if self._safed:
            raise DeviceError(f"motor {self.name} was made safe: enable it before commanding it")

    def _raise_fault(self) -> None:
        if self._fault is not None:
            raise self._fault

    def _send(
        self,
        frame: can.Message,
        kind: str,
        cmd: MitCommand,
        current_a: float | None,
        *,
        raw: bool = False,
        safe: bool = False,
        record: bool = True,
    ) -> bool:
        """Send one frame to this motor and remember it in bus order (the safe state is verified
        on these), then log it; a failing log callback never makes it look unsent. A send waits
        at most ``SEND_LOCK_TIMEOUT_S`` for another sender to this motor; a ``safe`` one then
        goes out anyway and returns False (its order among the frames is not known)."""
        ordered = self._tx_order.acquire(timeout=SEND_LOCK_TIMEOUT_S)
        if not ordered and not safe:
            raise DeviceError(
                f"motor {self.name}: another sender has been sending to it for more than "
                f"{SEND_LOCK_TIMEOUT_S * 1000:.0f} ms"
            )
        try:
            if raw:
                self._dispatcher.send_raw(frame)
            else:
                self._dispatcher.send(frame)
            with self._sent_lock:
                self._sent.append(frame)
                self._order_known = ordered
        finally:
            if ordered:
                self._tx_order.release()
        if record:
            self.record_sent()  # the log keeps the commands in the order they were sent
            self._record_command(frame, kind, cmd, current_a)
        return ordered

    def _record_command(
        self, frame: can.Message, kind: str, cmd: MitCommand, current_a: float | None
    ) -> None:
        """Give one sent command to ``on_command`` (stamped with its frame's send time)."""
        if self.on_command is None:
            return
        command = MotorCommand(
            name=self.name,
            motor_id=self.motor_id,
            kind=kind,
            position_rad=cmd.position_rad,
            velocity_rad_s=cmd.velocity_rad_s,
            kp=cmd.kp,
            kd=cmd.kd,
            torque_nm=cmd.torque_nm,
            current_a=current_a,
            timestamp=frame.timestamp,
        )
        call_quietly(self.on_command, command, what=f"motor {self.name}: on_command")

    def _limit(
        self, quantity: str, value: float, unit: str, lo: float, hi: float, why: str = ""
    ) -> LimitError:
        return LimitError(
            f"motor {self.name}: {quantity} {value:.4g} {unit}{why} outside the allowed range "
            f"[{lo:g}, {hi:g}] {unit}"
        )

    def _check_command(self, cmd: MitCommand, current_a: float | None) -> None:
        r, lim = self.ranges, self.limits
        p, v, kp, kd, t = cmd.position_rad, cmd.velocity_rad_s, cmd.kp, cmd.kd, cmd.torque_nm
        in_range = (  # every field finite and inside the protocol's range (NaN fails each test)
            -r.p_max_rad <= p <= r.p_max_rad
            and -r.v_max_rad_s <= v <= r.v_max_rad_s
            and 0.0 <= kp <= r.kp_max
            and 0.0 <= kd <= r.kd_max
            and -r.t_max_nm <= t <= r.t_max_nm
        )
        if not in_range:
            self._refuse_out_of_range(cmd)
        if kp > 0 and lim.position_rad is not None:
            lo, hi = lim.position_rad
            if not lo <= p <= hi:
                raise self._limit("position", p, "rad", lo, hi)
        torque = t
        state = self.state
        if state is not None and (kp > 0 or kd > 0):
            # What the motor will apply at the last reported state: the MIT law.
            torque = kp * (p - state.position_rad) + kd * (v - state.velocity_rad_s) + t
        why = "" if torque == t else " (predicted by the MIT law at the last state)"
        if why and not self._within_limits(torque):
            self._refuse_stale(state)
        if lim.torque_nm is not None and abs(torque) > lim.torque_nm:
            raise self._limit("torque", torque, "N·m", -lim.torque_nm, lim.torque_nm, why)
        if lim.current_a is not None:
            amps = current_a if current_a is not None else torque / self.torque_constant_nm_per_a
            if abs(amps) > lim.current_a:
                how = why or f" ({torque:.4g} N·m at {self.torque_constant_nm_per_a:g} N·m/A)"
                raise self._limit("current", amps, "A", -lim.current_a, lim.current_a, how)

    def _refuse_out_of_range(self, cmd: MitCommand) -> NoReturn:
        """Raise the ``LimitError`` naming the first field of ``cmd`` that is not a number or
        lies outside the protocol's range (the check's slow path: only a refused command)."""
        r = self.ranges
        for key, value in cmd.as_dict().items():
            if not math.isfinite(value):
                raise LimitError(f"motor {self.name}: {key} = {value!r} is not a number")
        packing = (
            ("position", cmd.position_rad, "rad", -r.p_max_rad, r.p_max_rad),
            ("velocity", cmd.velocity_rad_s, "rad/s", -r.v_max_rad_s, r.v_max_rad_s),
            ("kp", cmd.kp, "N·m/rad", 0.0, r.kp_max),
            ("kd", cmd.kd, "N·m·s/rad", 0.0, r.kd_max),
            ("torque", cmd.torque_nm, "N·m", -r.t_max_nm, r.t_max_nm),
        )
        for quantity, value, unit, lo, hi in packing:
            if not lo <= value <= hi:
                raise self._limit(quantity, value, unit, lo, hi, f" (the {self.protocol} range)")
        raise LimitError(f"motor {self.name}: {cmd} is outside the {self.protocol} range")

    def _within_limits(self, torque_nm: float) -> bool:
        """The torque, and its current at the torque constant, inside the rig's limits."""
        lim = self.limits
        if lim.torque_nm is not None and abs(torque_nm) > lim.torque_nm:
            return False
        amps = torque_nm / self.torque_constant_nm_per_a
        return lim.current_a is None or abs(amps) <= lim.current_a

    def _refuse_stale(self, state: MotorState | None) -> None:
        """A command over the limits only because the last reply is old: the motor stopped
        answering, and that is the fault (not the command, whose check needs a fresh state)."""
        if state is None:
            return
        age_s = time.monotonic() - state.received_monotonic_s
        if age_s > self.reply_timeout_s:
            raise DeviceTimeout(
                f"motor {self.name} (CAN ID {self.motor_id}, {self.protocol}) stopped answering: "
                f"its last reply is {age_s * 1000:.0f} ms old (reply timeout "
                f"{self.reply_timeout_s * 1000:.0f} ms), so a command cannot be checked against "
                "its state"
            )

    def _state_from(self, reply: MotorReply, msg: can.Message, seq: int) -> MotorState:
        kt = self.torque_constant_nm_per_a
        if reply.current_a is not None:
            current, torque = reply.current_a, reply.current_a * kt
        else:
            torque = reply.torque_nm or 0.0
            current = torque / kt
        return MotorState(
            name=self.name,
            motor_id=self.motor_id,
            position_rad=reply.position_rad,
            velocity_rad_s=reply.velocity_rad_s,
            current_a=current,
            torque_nm=torque,
            temperature_c=reply.temperature_c,
            error=reply.error or 0,
            error_name=reply.error_name or "none",
            timestamp=msg.timestamp,
            received_monotonic_s=time.monotonic(),
            seq=seq,
        )

    def _measured_fault(self, state: MotorState) -> BenchrigError | None:
        lim = self.limits
        if state.error:
            return DeviceError(
                f"motor {self.name} (CAN ID {self.motor_id}) reports {state.error_name} "
                f"(error {state.error}, {self.protocol})"
            )
        if (
            lim.temperature_c is not None
            and state.temperature_c is not None
            and state.temperature_c > lim.temperature_c
        ):
            return LimitError(
                f"motor {self.name}: temperature {state.temperature_c:g} °C above its limit "
                f"{lim.temperature_c:g} °C (allowed range up to {lim.temperature_c:g} °C)"
            )
        if lim.current_a is not None:
            ceiling = lim.current_a * (1.0 + lim.measured_tolerance)
            if abs(state.current_a) > ceiling:
                return self._limit("measured current", state.current_a, "A", -ceiling, ceiling)
        if lim.position_rad is not None:
            lo, hi = lim.position_rad
            if not lo <= state.position_rad <= hi:
                return self._limit("measured position", state.position_rad, "rad", lo, hi)
        return None

    def _continuity_fault(
        self, before: MotorState, state: MotorState, msg: can.Message
    ) -> DeviceError | None:
        """A position that moved further since the last reply than the motor can turn in that
        time (velocity limit x (time + slack) + two quanta): re-zeroed, or an encoder fault."""
        if self._jump_expected:
            return None
        jump = state.position_rad - before.position_rad
        dt_s = max(
            state.received_monotonic_s - before.received_monotonic_s,
            state.timestamp - before.timestamp,
            0.0,
        )
        reach = self._max_speed_rad_s * (dt_s + CONTINUITY_SLACK_S) + self._position_tolerance_rad
        if abs(jump) <= reach:
            return None
        return DeviceError(
            f"motor {self.name} (CAN ID {self.motor_id}): position jumped from "
            f"{before.position_rad:.3f} rad to {state.position_rad:.3f} rad ({jump:+.3f} rad) "
            f"in {dt_s * 1000:.1f} ms, more than it can turn ({reach:.3f} rad at "
            f"{self._max_speed_rad_s:g} rad/s): re-zeroed or an encoder fault; reply "
            f"{describe_frame(msg)}"
        )

    def _foreign_fault(self, msg: can.Message, frame: FrameClass) -> DeviceError:
        what = _FOREIGN_WHAT.get(frame.kind, f"a {frame.kind} frame")
        return DeviceError(
            f"motor {self.name} (CAN ID {self.motor_id}, {self.protocol}): {what} that "
            f"benchrig did not send was on the bus: {describe_frame(msg)}; another node is "
            "commanding the motor"
        )

    def _latch(self, fault: BenchrigError) -> bool:
        """Keep the first fault (the caller holds ``_cond``); True if this one was kept."""
        if self._fault is not None:
            return False
        self._fault = fault
        log.info("%s", fault)  # raised to the runner, which reports it once
        return True

    def _event(self, level: str, message: str) -> None:
        """Tell the run's log (outside any lock: the callback may be slow)."""
        call_quietly(self.on_event, level, message, what=f"motor {self.name}: on_event")

    def _on_frame(self, msg: can.Message, frame: FrameClass | None = None) -> None:
        """Notifier thread: a well-formed reply (decode, latch measured faults and position
        jumps, publish the state) or a command another node sent this motor (a fault). The
        offending frame of a fault is named in its message, which goes to the run's log."""
        frame = frame if frame is not None else self.codec.classify(msg)
        if frame.motor_id != self.motor_id:
            return
        if frame.commands_motor:
            fault = self._foreign_fault(msg, frame)
            with self._cond:
                self._latch(fault)
                self._cond.notify_all()
            self._foreign_frames += 1
            if self._foreign_frames <= FOREIGN_EVENTS_MAX:  # each one is evidence, to a point
                self._event("error", str(fault))
            return
        if frame.kind != REPLY:
            return
        reply = self.codec.decode_reply(msg, frame)
        if reply is None:
            return
        with self._cond:
            seq = self._seq + 1
            state = self._state_from(reply, msg, seq)
            found = self._measured_fault(state)
            if found is None and self._state is not None:
                found = self._continuity_fault(self._state, state, msg)
            latched = found is not None and self._latch(found)
            self._state, self._seq = state, seq
            self._cond.notify_all()
        if latched:
            self._event("error", str(found))
        if self.on_state is not None:
            try:
                self.on_state(state)
            except Exception as err:  # a broken recorder must stop the run, not the bus
                log.exception("motor %s: on_state callback failed", self.name)
                if self._fault is None:
                    self._fault = DeviceError(f"motor {self.name}: state callback failed: {err}")


def make_safe_together(
    motors: list[Ak60Motor],
    *,
    attempts: int = 3,
    ack_timeout_s: float | None = None,
    retry_pause_s: float = 0.002,
) -> list[SafeState]:
    """The safe sequence to every motor, in rounds: every motor's first try goes out before
    any retry (one motor's dead path never delays another's zero torque); a motor whose try
    failed is tried again straight on the interface, up to ``attempts`` times. Then each is
    verified, and with ``ack_timeout_s`` its reply waited for. Never raises for a bus."""
    tickets = [motor._seq for motor in motors]  # no lock: the receive side may not delay this
    errors: list[list[str]] = [[] for _ in motors]
    tries = [0] * len(motors)
    pending = list(range(len(motors)))
    for attempt in range(1, max(attempts, 1) + 1):
        if attempt > 1:
            time.sleep(retry_pause_s)
        failed = []
        for i in pending:
            tries[i] = attempt
            problem = motors[i].try_safe_sequence(attempt)
            if problem is not None:
                errors[i].append(problem)
                failed.append(i)
        pending = failed
        if not pending:
            break
    return [
        motor.safe_state(tries[i], errors[i], tickets[i], ack_timeout_s)
        for i, motor in enumerate(motors)
    ]

"""AK60-6 twins that answer on a python-can bus like the firmware, in either MIT variant.

One :class:`Ak60Twin` is one motor's firmware (classify, decode, obey, reply once per valid
frame: the query mode); a :class:`CanTwinNode` hosts the twins of a bus on one ``virtual`` bus
object and one thread, adds the reply latency, injects error-frame bursts, and counts every frame
it sees. The twins classify frames with the drivers' classifier: a remote, short or unknown frame
is counted by reason and never decoded, and no frame can stop the node's thread.
"""

from __future__ import annotations

import logging
import threading
import time
from array import array
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import can

from benchrig.devices.ak60.codec import MitCodec, MotorReply, codec_for
from benchrig.devices.ak60.frames import REPLY, SERVO
from benchrig.devices.ak60.ranges import DEFAULT_PROTOCOL, MIT_LEGACY, MitRanges
from benchrig.devices.timing import tighten_timer_slack
from benchrig.sim.world import SimWorld

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReceivedFrame:
    """A frame a twin received, decoded: what the motor was told, and when (world time)."""

    at_s: float
    kind: str
    fields: dict[str, Any]
    data_hex: str


class FrameHistory:
    """The newest ``capacity`` frames a twin received, oldest first (a sequence of
    :class:`ReceivedFrame`). Kept compact, preallocated (receipt time, CAN id and the 8 data
    bytes: 25 bytes a frame) and decoded again when read, so a day-long run costs no memory
    beyond the first frame: tests look at what came last, and at a short run's whole history."""

    def __init__(self, codec: MitCodec, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"keep_frames must be at least 1, got {capacity}")
        self._codec = codec
        self.capacity = capacity
        self._at = array("d", bytes(8 * capacity))
        self._id = array("I", bytes(4 * capacity))
        self._dlc = bytearray(capacity)
        self._data = bytearray(8 * capacity)
        self._count = 0  # frames appended, ever

    def append(self, at_s: float, msg: can.Message) -> None:
        """Keep one frame (the oldest falls off once the history is full)."""
        slot = self._count % self.capacity
        self._at[slot] = at_s
        self._id[slot] = msg.arbitration_id | (0x8000_0000 if msg.is_extended_id else 0)
        data = bytes(msg.data)[:8]
        self._dlc[slot] = len(data)
        self._data[8 * slot : 8 * slot + len(data)] = data
        self._count += 1

    def __len__(self) -> int:
        return min(self._count, self.capacity)

    def __getitem__(self, index: int) -> ReceivedFrame:
        size = len(self)
        if index < 0:
            index += size
        if not 0 <= index < size:
            raise IndexError("frame history index out of range")
        slot = (self._count - size + index) % self.capacity
        ident, dlc = self._id[slot], self._dlc[slot]
        msg = can.Message(
            arbitration_id=ident & 0x1FFF_FFFF,
            is_extended_id=bool(ident & 0x8000_0000),
            data=bytes(self._data[8 * slot : 8 * slot + dlc]),
        )
        decoded = self._codec.decode(msg)
        return ReceivedFrame(self._at[slot], decoded.kind, decoded.fields, decoded.data_hex)

    def __iter__(self) -> Iterator[ReceivedFrame]:
        for index in range(len(self)):
            yield self[index]

    def since(self, at_s: float) -> list[ReceivedFrame]:
        """The frames received at or after ``at_s`` (receipt times only grow)."""
        size = len(self)
        first = size
        while first > 0 and self._at[(self._count - size + first - 1) % self.capacity] >= at_s:
            first -= 1
        return [self[index] for index in range(first, size)]


@dataclass
class TwinCounters:
    """Frames seen on the bus, addressed to this motor, and replies sent; ``ignored``: frames
    dropped during the legacy zero pause; ``rejected``: frames on this motor's ids that the
    firmware must not act on, by reason (remote, wrong_length, ...)."""

    seen: int = 0
    received: int = 0
    replies: int = 0
    ignored: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)
    rejected: dict[str, int] = field(default_factory=dict)


class Ak60Twin:
    """One motor's firmware: obeys frames addressed to ``motor_id`` on joint ``joint``."""

    def __init__(
        self,
        world: SimWorld,
        joint: str,
        motor_id: int,
        *,
        protocol: str = DEFAULT_PROTOCOL,
        ranges: MitRanges | None = None,
        zero_pause_s: float = 0.5,
        keep_frames: int = 200_000,
    ) -> None:
        self.world = world
        self.joint = joint
        self.motor_id = motor_id
        self.protocol = protocol
        self.codec: MitCodec = codec_for(protocol, ranges)
        self.zero_pause_s = zero_pause_s
        self.keep_frames = keep_frames
        self.counters = TwinCounters()
        # The newest ``keep_frames`` frames (older ones fall off): 400 s at 500 Hz in 5 MB.
        self.received = FrameHistory(self.codec, keep_frames)
        self.silent_from_s: float | None = None
        self._paused_until_s = -1.0
        self._lock = threading.Lock()
        if protocol == MIT_LEGACY:
            world.set_active(joint, False)  # legacy firmware starts outside motor mode

    def frames_since(self, at_s: float) -> list[ReceivedFrame]:
        """Frames received at or after world time ``at_s``."""
        with self._lock:
            return self.received.since(at_s)

    def last_frame(self) -> ReceivedFrame | None:
        """The last frame received."""
        with self._lock:
            return self.received[-1] if self.received else None

    def pass_by(self) -> None:
        """A frame on another motor's id went by (counted as seen, not read)."""
        with self._lock:
            self.counters.seen += 1

    def handle(self, msg: can.Message) -> can.Message | None:
        """Obey one frame from the bus; the reply to send, if any. (The hot path of the twin:
        one classification, one decode of what is obeyed, one lock per frame.)"""
        now = self.world.now_s()
        frame = self.codec.classify(msg)
        mine = frame.motor_id == self.motor_id and frame.kind != REPLY
        with self._lock:
            counters = self.counters
            counters.seen += 1
            if not mine:
                return None  # another motor's, or a reply: not for this firmware
            if frame.reason is not None:
                counters.rejected[frame.reason] = counters.rejected.get(frame.reason, 0) + 1
                return None
            counters.received += 1
            counters.by_kind[frame.kind] = counters.by_kind.get(frame.kind, 0) + 1
            self.received.append(now, msg)
            if now < self._paused_until_s:  # legacy: control stops for a while after zeroing
                counters.ignored += 1
                return None
        at = self.world.frame_time(msg.timestamp)  # when the frame reached the motor
        self._obey(frame.kind, msg, now, at)
        if self.silent_from_s is not None and now >= self.silent_from_s:
            return None
        if self.protocol == MIT_LEGACY and frame.kind == "zero":
            return None  # answers again once the pause is over
        reply = self._reply(at)
        with self._lock:
            self.counters.replies += 1
        return reply

    def _obey(self, kind: str, msg: can.Message, now: float, at: float | None = None) -> None:
        """Act on a well-formed frame. Servo-mode frames are received and answered but not
        obeyed: this twin models MIT mode only."""
        world, joint = self.world, self.joint
        if kind == SERVO:
            return
        if kind == "command":
            cmd = self.codec.decode_command(bytes(msg.data))
            if self.protocol == MIT_LEGACY and not world.joints[joint].active:
                return  # outside motor mode commands are answered, not obeyed
            world.command(joint, cmd, at)
        elif kind == "enter":
            world.set_active(joint, True)
        elif kind == "exit":
            world.set_active(joint, False)
        elif kind in ("zero", "origin"):
            world.set_zero(joint)
            if kind == "zero":
                self._paused_until_s = now + self.zero_pause_s

    def _reply(self, at: float | None = None) -> can.Message:
        r = self.world.reading(self.joint, at)
        legacy = self.protocol == MIT_LEGACY
        return self.codec.encode_reply(
            MotorReply(
                motor_id=self.motor_id,
                position_rad=r.position_rad,
                velocity_rad_s=r.velocity_rad_s,
                current_a=None if legacy else r.current_a,
                torque_nm=r.torque_nm if legacy else None,
                temperature_c=r.temperature_c,
                error=r.error,
            )
        )


class CanTwinNode:
    """The motors' side of a bus: one python-can bus object, one thread, any number of twins."""

    def __init__(
        self,
        bus: can.BusABC,
        twins: list[Ak60Twin],
        *,
        reply_latency_s: float = 1e-4,
        owns_bus: bool = True,
    ) -> None:
        self.bus = bus
        self.twins = twins
        self.reply_latency_s = reply_latency_s
        self._owns_bus = owns_bus
        self._stop = threading.Event()
        self._error_bursts: list[tuple[float, int]] = []
        self._lock = threading.Lock()
        self.frames_seen = 0
        self.error_frames_sent = 0
        self.failure: BaseException | None = None
        #: Exceptions a twin raised on a frame: counted, logged once, never fatal to the node.
        self.handler_errors = 0
        self.last_handler_error: str | None = None
        self._thread = threading.Thread(target=self._run, name="sim-ak60-node", daemon=True)
        self._started = False
        #: The twins a frame on each motor id goes to (the id's low byte, in both protocols);
        #: a frame on no twin's id goes to all of them.
        self._by_id: dict[int, list[Ak60Twin]] = {}
        for twin in twins:
            self._by_id.setdefault(twin.motor_id & 0xFF, []).append(twin)

    def start(self) -> None:
        """Start answering."""
        if not self._started:
            self._started = True
            self._thread.start()

    def schedule_error_burst(self, at_world_s: float, count: int) -> None:
        """Send ``count`` error frames once the world clock reaches ``at_world_s``."""
        with self._lock:
            self._error_bursts.append((at_world_s, count))

    def _due_bursts(self) -> int:
        if not self._error_bursts:
            return 0
        now = self.twins[0].world.now_s() if self.twins else 0.0
        with self._lock:
            due = sum(c for t, c in self._error_bursts if t <= now)
            self._error_bursts = [(t, c) for t, c in self._error_bursts if t > now]
        return due

    def _run(self) -> None:
        tighten_timer_slack()  # replies go out on time without spinning (the GIL stays free)
        pending: deque[tuple[float, can.Message]] = deque()  # replies, in the order they are due
        try:
            while not self._stop.is_set():
                for _ in range(self._due_bursts()):
                    # CAN_ERR_FLAG style: bus error, protocol violation class.
                    self.bus.send(
                        can.Message(arbitration_id=0x088, is_error_frame=True, dlc=8, data=bytes(8))
                    )
                    self.error_frames_sent += 1
                self._send_due(pending)
                wait_s = 0.01 if not pending else max(0.0, pending[0][0] - time.perf_counter())
                msg = self.bus.recv(wait_s)
                if msg is None:
                    continue
                due = time.perf_counter() + self.reply_latency_s
                self.frames_seen += 1
                addressed = self._by_id.get(msg.arbitration_id & 0xFF, self.twins)
                for twin in self.twins:
                    if twin not in addressed:
                        twin.pass_by()
                        continue
                    reply = self._handle(twin, msg)
                    if reply is not None:
                        pending.append((due, reply))
        except Exception as err:  # the node must not die silently: tests check ``failure``
            if not self._stop.is_set():
                log.exception("simulated motor node failed")
                self.failure = err

    def _send_due(self, pending: deque[tuple[float, can.Message]]) -> None:
        """Send the replies whose latency is over: each motor answers ``reply_latency_s`` after
        its own command reached it, as motors on one bus do (not one after the other)."""
        while pending and pending[0][0] <= time.perf_counter():
            self.bus.send(pending.popleft()[1])

    def _handle(self, twin: Ak60Twin, msg: can.Message) -> can.Message | None:
        """One twin's answer to a frame; a twin that raises costs that frame, not the node."""
        try:
            return twin.handle(msg)
        except Exception as err:
            self.handler_errors += 1
            self.last_handler_error = f"{type(err).__name__}: {err}"
            if self.handler_errors == 1:
                log.exception("simulated motor %s failed on a frame", twin.joint)
            return None

    def close(self) -> None:
        """Stop the thread and shut the bus down (safe to call twice)."""
        self._stop.set()
        if self._started:
            self._thread.join(timeout=2.0)
        if self._owns_bus:
            self.bus.shutdown()

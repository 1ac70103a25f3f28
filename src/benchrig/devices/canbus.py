"""The CAN bus seam: a factory from the rig file, a TX tap, and one dispatcher per bus.

Two motors on one bus must share one socket and one receive side. :class:`CanDispatcher` owns
it (a thread reading the bus) and routes each received frame to the listener of the motor it
comes from, plus any taps (the recorder sees RX and TX). A control loop can take the receive
side over while it runs (:meth:`CanDispatcher.take_receive`) and read the bus itself between
its cycles: no thread wakes up per frame to contend with the loop for the GIL.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import can
from can.interfaces.virtual import VirtualBus

from benchrig.devices.ak60.frames import (
    R_ERROR_FRAME,
    R_UNKNOWN_ID,
    REPLY,
    FrameClass,
    describe_frame,
)
from benchrig.errors import DeviceError, RigError

log = logging.getLogger(__name__)

#: ``tap(message, direction)`` with direction ``"rx"`` or ``"tx"``.
FrameTap = Callable[[can.Message, str], None]
#: ``classify(message) -> FrameClass``: a codec's classifier (``classify_v3``, ...).
Classifier = Callable[[can.Message], FrameClass]


def open_bus(
    interface: str, channel: str | int, bitrate: int | None = None, **kwargs: Any
) -> can.BusABC:
    """A python-can bus by interface name (socketcan, slcan, pcan, gs_usb, kvaser, virtual, ...).

    The interface module is imported only now; a missing driver or library becomes a
    ``RigError`` naming the interface and what failed.
    """
    from can.interfaces import VALID_INTERFACES

    from benchrig.devices.unix_can import UNIX_CAN_INTERFACE, UnixCanBus

    if interface == UNIX_CAN_INTERFACE:  # the simulated rig's wire between processes
        try:
            return UnixCanBus(str(channel))
        except can.CanError as err:
            raise RigError(f"cannot open CAN {interface} channel {channel!r}: {err}") from err
    if interface not in VALID_INTERFACES:
        import difflib

        hint = difflib.get_close_matches(interface, sorted(VALID_INTERFACES), n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise RigError(
            f"unknown CAN interface {interface!r}{tip}; python-can knows "
            f"{', '.join(sorted(VALID_INTERFACES))}"
        )
    options = dict(kwargs)
    if bitrate is not None:
        options["bitrate"] = bitrate
    try:
        if interface == "virtual":
            return LeanVirtualBus(channel=channel, **options)
        return can.Bus(interface=interface, channel=channel, **options)
    except can.CanInterfaceNotImplementedError as err:
        raise RigError(
            f"CAN interface {interface!r} is not usable here: {err} (install its driver or "
            "python-can extra)"
        ) from err
    except (can.CanError, OSError, ValueError, ImportError) as err:
        raise RigError(f"cannot open CAN {interface} channel {channel!r}: {err}") from err


class LeanVirtualBus(VirtualBus):
    """python-can's ``virtual`` bus (the same channels: it talks to any other virtual bus of
    its channel), sending each receiver its copy of a frame built directly instead of through
    ``copy.deepcopy`` (a fifth of the cost, on the control loop's path); the rest is as is."""

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Put a copy of ``msg`` (stamped now, unless timestamps are preserved) in every other
        receiver's queue of the channel, as :class:`VirtualBus` does."""
        self._check_if_open()
        timestamp = msg.timestamp if self.preserve_timestamps else time.time()
        all_sent = True
        for bus_queue in self.channel:
            if bus_queue is self.queue and not self.receive_own_messages:
                continue
            copy = can.Message(
                timestamp=timestamp,
                arbitration_id=msg.arbitration_id,
                is_extended_id=msg.is_extended_id,
                is_remote_frame=msg.is_remote_frame,
                is_error_frame=msg.is_error_frame,
                channel=self.channel_id,
                dlc=msg.dlc,
                data=bytearray(msg.data),
                is_fd=msg.is_fd,
                is_rx=bus_queue is not self.queue,
                bitrate_switch=msg.bitrate_switch,
                error_state_indicator=msg.error_state_indicator,
            )
            try:
                bus_queue.put(copy, block=True, timeout=timeout)
            except queue.Full:
                all_sent = False
        if not all_sent:
            raise can.CanOperationError("Could not send message to one or more recipients")


class TappedBus(can.BusABC):
    """A bus wrapper that shows every sent frame to its TX listeners (RX passes through).

    A listener that raises is logged and counted, never passed to the sender: whatever the
    recorder or a live view does, a frame that reached the bus counts as sent.
    """

    def __init__(self, bus: can.BusABC, *, owns_bus: bool = True) -> None:
        self._bus = bus
        self._owns_bus = owns_bus
        self._tx_listeners: tuple[Callable[[can.Message], None], ...] = ()  # replaced whole
        self._tx_lock = threading.Lock()
        self.listener_errors = 0
        self.channel_info = f"tapped {bus.channel_info}"
        super().__init__(channel=getattr(bus, "channel", None) or "tapped")

    @property
    def inner(self) -> can.BusABC:
        """The wrapped bus."""
        return self._bus

    def add_tx_listener(self, listener: Callable[[can.Message], None]) -> None:
        """Call ``listener(msg)`` after each successful send (from the sending thread)."""
        self._tx_listeners = (*self._tx_listeners, listener)

    def remove_tx_listener(self, listener: Callable[[can.Message], None]) -> None:
        """Stop calling ``listener``."""
        listeners = list(self._tx_listeners)
        listeners.remove(listener)
        self._tx_listeners = tuple(listeners)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send on the wrapped bus, stamp the frame with the send time, then show it. Another
        sender is waited for at most ``timeout`` too (``CanOperationError`` after it)."""
        if not self._tx_lock.acquire(timeout=-1 if timeout is None else timeout):
            raise can.CanOperationError(f"the bus was busy with another sender for {timeout} s")
        try:
            self._bus.send(msg, timeout)
            msg.timestamp = time.time()
            msg.is_rx = False
        finally:
            self._tx_lock.release()
        self.show_tx(msg)

    def send_raw(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send on the wrapped bus without taking the wrapper's lock (a last resort for the
        safe state, when a sender may be stuck inside :meth:`send`), then show it."""
        self._bus.send(msg, timeout)
        msg.timestamp = time.time()
        msg.is_rx = False
        self.show_tx(msg)

    def show_tx(self, msg: can.Message) -> None:
        """Show a sent frame to the TX listeners; their exceptions are logged, not raised."""
        for listener in self._tx_listeners:
            try:
                listener(msg)
            except Exception:  # a broken listener must never make a sent frame look unsent
                self.listener_errors += 1
                if self.listener_errors == 1:
                    log.exception("a CAN TX listener failed (further failures are counted)")

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self._bus.recv(timeout), False

    def fileno(self) -> int:
        """The wrapped bus's file descriptor, where it has one."""
        return self._bus.fileno()

    def shutdown(self) -> None:
        """Shut the wrapped bus down if this wrapper owns it (safe to call twice)."""
        if self._is_shutdown:
            return
        super().shutdown()
        if self._owns_bus:
            self._bus.shutdown()


#: ``callback(message, frame_class)``: a well-formed reply of a motor, or a well-formed command
#: to it that this host did not send (the dispatcher never passes anything else).
MotorListener = Callable[[can.Message, FrameClass], None]


class _Route:
    __slots__ = ("callbacks", "classify")

    def __init__(self, classify: Classifier) -> None:
        self.classify = classify
        self.callbacks: dict[int, MotorListener] = {}


@dataclass
class BusCounters:
    """What a dispatcher saw on its bus besides the frames it delivered: ignored frames by
    reason, echoes of its own frames, and failures it absorbed (listeners, the receive path)."""

    ignored: dict[str, int] = field(default_factory=dict)
    delivered: int = 0
    echoes: int = 0
    listener_errors: int = 0
    receive_errors: int = 0
    last_receive_error: str | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready counters (for the log's metadata)."""
        return {
            "ignored": dict(sorted(self.ignored.items())),
            "ignored_total": sum(self.ignored.values()),
            "delivered": self.delivered,
            "echoes": self.echoes,
            "listener_errors": self.listener_errors,
            "receive_errors": self.receive_errors,
            "last_receive_error": self.last_receive_error,
        }


class CanDispatcher(can.Listener):
    """One receive side per bus: frames go to motor listeners by motor ID and to every tap.

    Every received frame is classified (per protocol, by the codec's classifier) before any
    field is read: well-formed replies go to their motor, well-formed commands that another
    node sent to one of our motors go to that motor (a foreign command), everything else is
    counted by reason. Nothing a frame does can raise into the receive thread, and the
    receive path has no say over :meth:`send`: a frame is always attempted.
    """

    #: Frames one :meth:`poll` routes at most (a flood is read over several cycles).
    POLL_MAX_FRAMES = 64

    _registry: ClassVar[dict[int, CanDispatcher]] = {}
    _registry_lock: ClassVar[threading.Lock] = threading.Lock()

    def __init__(self, bus: can.BusABC, *, notifier_timeout_s: float = 0.02) -> None:
        self._own_wrapper = not isinstance(bus, TappedBus)
        self.bus = bus if isinstance(bus, TappedBus) else TappedBus(bus, owns_bus=False)
        self._raw_bus = bus
        self._routes: dict[str, _Route] = {}
        self._taps: list[FrameTap] = []
        #: What a frame goes through, replaced whole on a change (read without the lock).
        self._route_list: tuple[_Route, ...] = ()
        self._tap_list: tuple[FrameTap, ...] = ()
        self._lock = threading.Lock()
        self._users = 0
        self.counters = BusCounters()
        self.failure: BaseException | None = None
        #: ``on_first_ignored(reason, message)``: called once per reason (for a log event).
        self.on_first_ignored: Callable[[str, can.Message], None] | None = None
        self.bus.add_tx_listener(self._on_tx)
        self._receive_timeout_s = notifier_timeout_s
        #: Who reads the bus: the receive thread, or (``_lent``) a loop that took it over.
        self._receive_cond = threading.Condition()
        self._lent = False
        self._reading = False
        self._closing = threading.Event()
        self._receiver: threading.Thread | None = threading.Thread(
            target=self._receive, name=f"benchrig-can-rx {self.channel_info}", daemon=True
        )
        self._receiver.start()

    # ---- sharing ------------------------------------------------------------------------
    @classmethod
    def acquire(cls, bus: can.BusABC | CanDispatcher) -> CanDispatcher:
        """The dispatcher of ``bus`` (created on first use); pair with :meth:`release`."""
        if isinstance(bus, CanDispatcher):
            with cls._registry_lock:
                bus._users += 1
            return bus
        with cls._registry_lock:
            dispatcher = cls._registry.get(id(bus))
            if dispatcher is None or dispatcher.closed:
                dispatcher = cls(bus)
                cls._registry[id(bus)] = dispatcher
            dispatcher._users += 1
            return dispatcher

    def release(self) -> None:
        """One user less; the last one stops the receive thread (the bus stays open)."""
        with self._registry_lock:
            self._users -= 1
            last = self._users <= 0
            if last and self._registry.get(id(self._raw_bus)) is self:
                del self._registry[id(self._raw_bus)]
        if last:
            self.close()

    # ---- wiring -------------------------------------------------------------------------
    def add_motor(
        self, protocol: str, classify: Classifier, motor_id: int, callback: MotorListener
    ) -> None:
        """Deliver the replies of ``motor_id`` (as ``classify`` names them) to ``callback``,
        and any well-formed command to it that this host did not send."""
        with self._lock:
            route = self._routes.setdefault(protocol, _Route(classify))
            if motor_id in route.callbacks:
                raise RigError(f"two motors with CAN ID {motor_id} ({protocol}) on one bus")
            route.callbacks[motor_id] = callback
            self._route_list = tuple(self._routes.values())

    def remove_motor(self, protocol: str, motor_id: int) -> None:
        """Stop delivering the frames of ``motor_id``."""
        with self._lock:
            route = self._routes.get(protocol)
            if route is not None:
                route.callbacks.pop(motor_id, None)

    def add_tap(self, tap: FrameTap) -> None:
        """Show every frame, received (``"rx"``) and sent (``"tx"``), to ``tap``."""
        with self._lock:
            self._taps.append(tap)
            self._tap_list = tuple(self._taps)

    def remove_tap(self, tap: FrameTap) -> None:
        """Stop showing frames to ``tap``."""
        with self._lock:
            if tap in self._taps:
                self._taps.remove(tap)
            self._tap_list = tuple(self._taps)

    @property
    def frames_seen(self) -> int:
        """Frames received so far: delivered, echoed or ignored (whatever their fate)."""
        c = self.counters
        return c.delivered + c.echoes + sum(c.ignored.values())

    def wait_quiet(self, idle_s: float = 0.05, timeout_s: float = 1.0) -> bool:
        """Wait until no frame has come for ``idle_s`` (the frames already on their way are
        routed, counted and shown to the taps), at most ``timeout_s``; True if it went quiet."""
        deadline = time.monotonic() + timeout_s
        seen, since = self.frames_seen, time.monotonic()
        while True:
            now = time.monotonic()
            if now - since >= idle_s:
                return True
            if now >= deadline:
                return False
            time.sleep(min(0.01, idle_s))
            if self.frames_seen != seen:
                seen, since = self.frames_seen, time.monotonic()

    @property
    def error_frames(self) -> int:
        """Error frames the bus has carried since the dispatcher started."""
        return self.counters.ignored.get(R_ERROR_FRAME, 0)

    @property
    def channel_info(self) -> str:
        """The bus as python-can names it."""
        return str(self._raw_bus.channel_info)

    def send(self, msg: can.Message, timeout: float | None = 0.05) -> None:
        """Send a frame (taps see it as ``"tx"``); a bus that refuses it raises ``DeviceError``.

        Never refused because of the receive side: a broken receive path (``failure``) is
        reported through the missing replies, not by silencing commands.
        """
        try:
            self.bus.send(msg, timeout)
        except can.CanError as err:
            raise DeviceError(f"cannot send on CAN bus {self.channel_info}: {err}") from err

    def send_raw(self, msg: can.Message, timeout: float | None = 0.05) -> None:
        """Send straight on the wrapped bus, past the TX lock (the safe state's retry)."""
        try:
            self.bus.send_raw(msg, timeout)
        except can.CanError as err:
            raise DeviceError(f"cannot send on CAN bus {self.channel_info}: {err}") from err

    # ---- the receive side ---------------------------------------------------------------
    def _receive(self) -> None:
        """The receive thread: read and route frames, except while a loop has taken over."""
        cond = self._receive_cond
        while True:
            with cond:
                while self._lent and not self._closing.is_set():
                    cond.wait(0.1)
                if self._closing.is_set():
                    return
                self._reading = True
            try:
                msg = self.bus.recv(self._receive_timeout_s)
                if msg is not None:
                    self.on_message_received(msg)
            except Exception as exc:  # the interface failed: count it, back off, go on
                self.on_error(exc)
            finally:
                with cond:
                    self._reading = False
                    cond.notify_all()

    def take_receive(self, timeout_s: float = 1.0) -> bool:
        """Take the receive side over from the thread (it parks after the frame it is reading):
        from now on the caller reads the bus with :meth:`poll` until :meth:`give_back_receive`.
        False if the thread did not let go within ``timeout_s`` (it keeps receiving)."""
        with self._receive_cond:
            self._lent = True
            if self._receive_cond.wait_for(lambda: not self._reading, timeout_s):
                return True
            self._lent = False
            return False

    @property
    def receive_taken(self) -> bool:
        """True while a loop reads the bus itself (the receive thread is parked)."""
        return self._lent

    def give_back_receive(self) -> None:
        """Hand the receive side back to the thread (after :meth:`take_receive`)."""
        with self._receive_cond:
            self._lent = False
            self._receive_cond.notify_all()

    def poll(self, wait_s: float = 0.0, max_frames: int | None = None) -> int:
        """Route the frames that came (at most ``max_frames``, by default ``POLL_MAX_FRAMES``);
        how many. With ``wait_s`` the first frame is waited for that long (the GIL is free
        meanwhile). Only for the holder of the receive side. A failing interface is counted as
        the thread counts it, without its back-off (the loop's missed replies report a dead
        bus)."""
        routed = 0
        most = self.POLL_MAX_FRAMES if max_frames is None else max_frames
        while routed < most:
            try:
                msg = self.bus.recv(wait_s if routed == 0 and wait_s > 0 else 0.0)
            except Exception as exc:
                self._receive_failed(exc)
                break
            if msg is None:
                break
            self.on_message_received(msg)
            routed += 1
        return routed

    # ---- can.Listener -------------------------------------------------------------------
    def on_message_received(self, msg: can.Message) -> None:
        """The receiver: taps first, then the motor the frame concerns; never raises."""
        try:
            self._dispatch(msg)
        except Exception:  # nothing received may stop the receive side
            self._listener_failed("routing a received frame")

    def _dispatch(self, msg: can.Message) -> None:
        taps, routes = self._tap_list, self._route_list
        for tap in taps:
            try:
                tap(msg, "rx")
            except Exception:
                self._listener_failed("a CAN RX tap")
        reason: str | None = None
        for route in routes:
            frame = route.classify(msg)
            if not frame.well_formed:
                reason = reason or frame.reason
                continue
            callback = route.callbacks.get(frame.motor_id) if frame.motor_id is not None else None
            if callback is None:
                reason = reason or R_UNKNOWN_ID  # a motor nobody here drives
                continue
            if frame.kind != REPLY and msg.is_rx is False:
                self.counters.echoes += 1  # our own frame, echoed by the interface
                return
            self.counters.delivered += 1
            try:
                callback(msg, frame)
            except Exception:
                self._listener_failed(f"the listener of motor {frame.motor_id}")
            return
        if not routes:
            reason = R_ERROR_FRAME if msg.is_error_frame else R_UNKNOWN_ID
        self._ignore(reason or R_UNKNOWN_ID, msg)

    def _ignore(self, reason: str, msg: can.Message) -> None:
        ignored = self.counters.ignored
        ignored[reason] = ignored.get(reason, 0) + 1
        if ignored[reason] == 1 and reason != R_ERROR_FRAME:
            log.warning(
                "CAN bus %s: ignored a frame (%s): %s; further ones are counted",
                self.channel_info,
                reason,
                describe_frame(msg),
            )
            if self.on_first_ignored is not None:
                try:
                    self.on_first_ignored(reason, msg)
                except Exception:
                    self._listener_failed("the ignored-frame hook")

    def _listener_failed(self, what: str) -> None:
        self.counters.listener_errors += 1
        if self.counters.listener_errors == 1:
            log.exception(
                "CAN bus %s: %s failed (further failures are counted)", self.channel_info, what
            )

    def on_error(self, exc: Exception) -> None:
        """The receive path failed (the interface raised in ``recv``): count it and back off.
        Sending is not affected; a dead receive path shows as missing replies, which the
        motors report."""
        self._receive_failed(exc)
        time.sleep(0.05)  # the thread retries at once; do not spin on a dead bus

    def _receive_failed(self, exc: Exception) -> None:
        self.counters.receive_errors += 1
        self.counters.last_receive_error = f"{type(exc).__name__}: {exc}"
        if self.failure is None:
            log.error("CAN bus %s: receiving failed: %s", self.channel_info, exc)
        self.failure = exc

    def _on_tx(self, msg: can.Message) -> None:
        for tap in self._tap_list:
            tap(msg, "tx")

    # ---- lifetime -----------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once the receive thread is stopped."""
        return self._receiver is None

    def close(self) -> None:
        """Stop the receive thread (safe to call twice); the bus is the owner's to shut."""
        receiver, self._receiver = self._receiver, None
        if receiver is not None:
            with self._receive_cond:
                self._closing.set()
                self._receive_cond.notify_all()
            if receiver is not threading.current_thread():
                receiver.join(timeout=2.0)
            self.bus.remove_tx_listener(self._on_tx)
            if self._own_wrapper:
                self.bus.shutdown()  # the wrapper only: it does not own the bus

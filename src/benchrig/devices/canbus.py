"""The CAN bus seam: a factory from the rig file, a TX tap, and one dispatcher per bus.

Two motors on one bus must share one socket and one ``can.Notifier`` (python-can refuses a
second Notifier on a bus). :class:`CanDispatcher` owns that Notifier and routes each received
frame to the listener of the motor it comes from, plus any taps (the recorder sees RX and TX).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, ClassVar

import can

from benchrig.errors import DeviceError, RigError

log = logging.getLogger(__name__)

#: ``tap(message, direction)`` with direction ``"rx"`` or ``"tx"``.
FrameTap = Callable[[can.Message, str], None]
#: ``router(message) -> motor_id | None``: which motor a frame is a reply from.
Router = Callable[[can.Message], int | None]


def open_bus(
    interface: str, channel: str | int, bitrate: int | None = None, **kwargs: Any
) -> can.BusABC:
    """A python-can bus by interface name (socketcan, slcan, pcan, gs_usb, kvaser, virtual, ...).

    The interface module is imported only now; a missing driver or library becomes a
    ``RigError`` naming the interface and what failed.
    """
    from can.interfaces import VALID_INTERFACES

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
        return can.Bus(interface=interface, channel=channel, **options)
    except can.CanInterfaceNotImplementedError as err:
        raise RigError(
            f"CAN interface {interface!r} is not usable here: {err} (install its driver or "
            "python-can extra)"
        ) from err
    except (can.CanError, OSError, ValueError, ImportError) as err:
        raise RigError(f"cannot open CAN {interface} channel {channel!r}: {err}") from err


class TappedBus(can.BusABC):
    """A bus wrapper that shows every sent frame to its TX listeners (RX passes through)."""

    def __init__(self, bus: can.BusABC, *, owns_bus: bool = True) -> None:
        self._bus = bus
        self._owns_bus = owns_bus
        self._tx_listeners: list[Callable[[can.Message], None]] = []
        self._tx_lock = threading.Lock()
        self.channel_info = f"tapped {bus.channel_info}"
        super().__init__(channel=getattr(bus, "channel", None) or "tapped")

    @property
    def inner(self) -> can.BusABC:
        """The wrapped bus."""
        return self._bus

    def add_tx_listener(self, listener: Callable[[can.Message], None]) -> None:
        """Call ``listener(msg)`` after each successful send (from the sending thread)."""
        self._tx_listeners.append(listener)

    def remove_tx_listener(self, listener: Callable[[can.Message], None]) -> None:
        """Stop calling ``listener``."""
        self._tx_listeners.remove(listener)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send on the wrapped bus, stamp the frame with the send time, then show it."""
        with self._tx_lock:
            self._bus.send(msg, timeout)
            msg.timestamp = time.time()
            msg.is_rx = False
        for listener in list(self._tx_listeners):
            listener(msg)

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


class _Route:
    __slots__ = ("callbacks", "router")

    def __init__(self, router: Router) -> None:
        self.router = router
        self.callbacks: dict[int, Callable[[can.Message], None]] = {}


class CanDispatcher(can.Listener):
    """One Notifier per bus: frames go to motor listeners by motor ID and to every tap.

    Routers are per protocol (a codec's ``reply_motor_id``) so motors of both variants could
    share a bus. Error frames and bus failures are counted and shown to the taps; a failure of
    the bus itself is latched and re-raised to every motor as a ``DeviceError``.
    """

    _registry: ClassVar[dict[int, CanDispatcher]] = {}
    _registry_lock: ClassVar[threading.Lock] = threading.Lock()

    def __init__(self, bus: can.BusABC, *, notifier_timeout_s: float = 0.02) -> None:
        self._own_wrapper = not isinstance(bus, TappedBus)
        self.bus = bus if isinstance(bus, TappedBus) else TappedBus(bus, owns_bus=False)
        self._raw_bus = bus
        self._routes: dict[str, _Route] = {}
        self._taps: list[FrameTap] = []
        self._lock = threading.Lock()
        self._users = 0
        self.error_frames = 0
        self.failure: BaseException | None = None
        self.bus.add_tx_listener(self._on_tx)
        self._notifier: can.Notifier | None = can.Notifier(
            self.bus, [self], timeout=notifier_timeout_s
        )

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
        """One user less; the last one stops the Notifier (the bus stays open)."""
        with self._registry_lock:
            self._users -= 1
            last = self._users <= 0
            if last and self._registry.get(id(self._raw_bus)) is self:
                del self._registry[id(self._raw_bus)]
        if last:
            self.close()

    # ---- wiring -------------------------------------------------------------------------
    def add_motor(
        self, protocol: str, router: Router, motor_id: int, callback: Callable[[can.Message], None]
    ) -> None:
        """Deliver the replies of ``motor_id`` (as ``router`` reads them) to ``callback``."""
        with self._lock:
            route = self._routes.setdefault(protocol, _Route(router))
            if motor_id in route.callbacks:
                raise RigError(f"two motors with CAN ID {motor_id} ({protocol}) on one bus")
            route.callbacks[motor_id] = callback

    def remove_motor(self, protocol: str, motor_id: int) -> None:
        """Stop delivering the replies of ``motor_id``."""
        with self._lock:
            route = self._routes.get(protocol)
            if route is not None:
                route.callbacks.pop(motor_id, None)

    def add_tap(self, tap: FrameTap) -> None:
        """Show every frame, received (``"rx"``) and sent (``"tx"``), to ``tap``."""
        with self._lock:
            self._taps.append(tap)

    def remove_tap(self, tap: FrameTap) -> None:
        """Stop showing frames to ``tap``."""
        with self._lock:
            if tap in self._taps:
                self._taps.remove(tap)

    def send(self, msg: can.Message, timeout: float | None = 0.05) -> None:
        """Send a frame (taps see it as ``"tx"``); a failing bus raises ``DeviceError``."""
        if self.failure is not None:
            raise DeviceError(f"CAN bus {self._raw_bus.channel_info} failed: {self.failure}")
        try:
            self.bus.send(msg, timeout)
        except can.CanError as err:
            raise DeviceError(
                f"cannot send on CAN bus {self._raw_bus.channel_info}: {err}"
            ) from err

    # ---- can.Listener -------------------------------------------------------------------
    def on_message_received(self, msg: can.Message) -> None:
        """Notifier thread: taps first, then the motor the frame is from."""
        with self._lock:
            taps = list(self._taps)
            routes = list(self._routes.values())
        for tap in taps:
            tap(msg, "rx")
        if msg.is_error_frame:
            self.error_frames += 1
            return
        for route in routes:
            motor_id = route.router(msg)
            if motor_id is not None:
                callback = route.callbacks.get(motor_id)
                if callback is not None:
                    callback(msg)

    def on_error(self, exc: Exception) -> None:
        """The bus failed under the Notifier: latch it (motors raise it) and back off."""
        if self.failure is None:
            log.error("CAN bus %s failed: %s", self._raw_bus.channel_info, exc)
        self.failure = exc
        time.sleep(0.05)  # the Notifier retries at once; do not spin on a dead bus

    def _on_tx(self, msg: can.Message) -> None:
        with self._lock:
            taps = list(self._taps)
        for tap in taps:
            tap(msg, "tx")

    # ---- lifetime -----------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once the Notifier is stopped."""
        return self._notifier is None

    def close(self) -> None:
        """Stop the Notifier thread (safe to call twice); the bus is the owner's to shut."""
        notifier, self._notifier = self._notifier, None
        if notifier is not None:
            notifier.stop(timeout=2.0)
            self.bus.remove_tx_listener(self._on_tx)
            if self._own_wrapper:
                self.bus.shutdown()  # the wrapper only: it does not own the bus

"""The simulated rig: the world, the motor twins on a virtual CAN channel, the scale and ESP32
twins on ptys, an optional slcan adapter, faults, and an operator who does what is asked.

A rig is built from the endpoints (``can_channel``, ``scale_port``, ``esp32_port``,
``slcan_port``) with the very same drivers as the hardware. With ``can_interface="benchrig-unix"``
the motors' channel is a wire other processes reach (``benchrig.devices.unix_can``, hosted by the
twins' node): how ``benchrig.sim.host`` runs the bench in a process of its own.
"""

from __future__ import annotations

import itertools
import logging
import os
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import can

from benchrig.devices.ak60.ranges import DEFAULT_PROTOCOL, MitRanges
from benchrig.devices.canbus import open_bus
from benchrig.devices.esp32_protocol import AxisConfig
from benchrig.devices.unix_can import UNIX_CAN_INTERFACE, CanHub
from benchrig.errors import InputError, RigError
from benchrig.model import Calibration, LinkLengths
from benchrig.model.legs import split_name
from benchrig.sim.ak60_twin import Ak60Twin, CanTwinNode
from benchrig.sim.esp32_twin import Esp32Twin
from benchrig.sim.faults import Fault, parse_faults
from benchrig.sim.ground import GroundParams, Load
from benchrig.sim.ground_log import GroundLog, Writer
from benchrig.sim.legs_world import LegWorlds
from benchrig.sim.scale_twin import ScaleParams, ScaleTwin
from benchrig.sim.slcan_twin import SlcanTwin
from benchrig.sim.world import SimWorld, WorldParams

log = logging.getLogger(__name__)

_CHANNELS = itertools.count(1)
DEFAULT_MOTOR_IDS: dict[str, int] = {"A": 1, "D": 2}


@dataclass(frozen=True)
class BenchEndpoints:
    """What a rig connects to."""

    can_interface: str
    can_channel: str
    scale_port: str
    esp32_port: str
    slcan_port: str | None
    motor_ids: dict[str, int]
    protocol: str


class SimOperator:
    """Performs the physical actions a prompt asks for and answers like an operator."""

    ACTIONS: tuple[str, ...] = (
        "clamp",
        "release",
        "set_lengths",
        "read_scale",
        "set_ground",
        "clear_ground",
    )
    #: A person reading the display watches it change this many times, then until it holds
    #: still (at most ``READ_TIMEOUT_S``), before typing what it shows.
    READ_UPDATES = 3
    READ_TIMEOUT_S = 5.0

    def __init__(self, world: SimWorld | LegWorlds, scale: ScaleTwin) -> None:
        self.world = world
        self.scale = scale
        self.transcript: list[tuple[str, str]] = []

    def _said(self, asked: str, answer: str) -> str:
        self.transcript.append((asked, answer))
        return answer

    def clamp(self) -> str:
        """Clamp the foot to the rail where it is (and clear the scale's peak hold)."""
        x, y = self.world.clamp()
        self.scale.reset_peak()
        return self._said("clamp", f"clamped: foot held at ({x:.4f}, {y:.4f}) m")

    def release(self) -> str:
        """Release the clamp."""
        self.world.release()
        return self._said("release", "released")

    def set_lengths(self, **lengths: float | str) -> str:
        """Move links by hand (``B="15 cm"`` or metres): "move B and C to the 15 cm holes"."""
        from benchrig.units import parse_quantity

        metres = {k: parse_quantity(v, "length") for k, v in lengths.items()}
        self.world.set_lengths(**metres)
        done = ", ".join(f"{k}={v:.3f} m" for k, v in metres.items())
        return self._said(f"set_lengths {done}", f"done: {done}")

    def read_scale(self, peak: bool = False) -> str:
        """What the scale display (or its peak-hold value) shows once it has settled, as typed
        (``10.6 kg``): a person watches it for a few updates before reading it."""
        self.scale.wait_settled(self.READ_UPDATES, self.READ_TIMEOUT_S)
        return self._said("read_scale", self.scale.display_text(peak=peak))

    def set_ground(
        self,
        y: float,
        mass_kg: float = 0.0,
        static_friction: float = 0.0,
        kinetic_friction: float = 0.0,
    ) -> str:
        """Lower the leg onto the carriage for a walk on the stance line at ``y`` (m): the rail
        stop set so the carriage's surface is the bench's engagement above it; hook the load."""
        engagement = self.world.ground_params.engagement_m
        load = Load(mass_kg, static_friction, kinetic_friction)
        self.world.engage_ground(y + engagement, load)
        self.world.wait_s(self.world.ground_params.lowering_s)  # the leg comes down slowly
        what = f"{mass_kg:.3g} kg load hooked" if mass_kg > 0 else "no load"
        return self._said(
            f"set_ground y={y:.4f}",
            f"leg on the carriage, surface at {(y + engagement) * 1000:.1f} mm, {what}",
        )

    def clear_ground(self) -> str:
        """Lift the leg off the carriage onto its stop; unhook the load."""
        self.world.clear_ground()
        return self._said("clear_ground", "leg lifted off the carriage, load unhooked")

    def ask(self, prompt: str) -> str:
        """Answer a prompt: a scale reading when one is asked for, else ``ok``."""
        if "scale" in prompt.lower() or "reading" in prompt.lower():
            return self._said(prompt, self.scale.display_text())
        return self._said(prompt, "ok")

    def perform(self, action: str, **params: float | str) -> str:
        """Do a named action (``clamp``, ``release``, ``set_lengths``, ``read_scale``)."""
        match action:
            case "clamp":
                return self.clamp()
            case "release":
                return self.release()
            case "set_lengths":
                return self.set_lengths(**params)
            case "read_scale":
                return self.read_scale()
            case "set_ground":
                return self.set_ground(**{k: float(v) for k, v in params.items()})
            case "clear_ground":
                return self.clear_ground()
        import difflib

        hint = difflib.get_close_matches(action, self.ACTIONS, n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise InputError(
            f"the simulated operator cannot {action!r}{tip}; actions: {', '.join(self.ACTIONS)}"
        )


class SimulatedBench:
    """The whole simulated rig as a context manager; ``close()`` stops every thread and fd."""

    #: Marks everything this bench produces as simulated, at the source.
    simulated = True

    def __init__(
        self,
        *,
        protocol: str = DEFAULT_PROTOCOL,
        lengths: LinkLengths | str = "baseline",
        motor_ids: dict[str, int] | None = None,
        ranges: MitRanges | None = None,
        faults: Iterable[str | Fault] = (),
        world_params: WorldParams | None = None,
        calibration: dict[str, Calibration] | None = None,
        torque_constants: dict[str, float] | None = None,
        scale_params: ScaleParams | None = None,
        axes: dict[str, AxisConfig] | None = None,
        reply_latency_s: float = 1e-4,
        legacy_zero_pause_s: float = 0.5,
        instant: bool = False,
        slcan: bool = False,
        candump_path: str | os.PathLike[str] | None = None,
        channel: str | None = None,
        ground: GroundParams | None = None,
        legs: Sequence[str] = (),
        can_interface: str = "virtual",
    ) -> None:
        self.protocol = protocol
        self.motor_ids = dict(motor_ids or DEFAULT_MOTOR_IDS)
        self.faults = parse_faults(faults)
        self.instant = instant
        self.can_interface = can_interface
        self.can_channel = channel or f"benchrig-sim-{os.getpid()}-{next(_CHANNELS)}"
        self._closed = False
        self._started = False
        self._closers: list[_Closeable] = []
        self._recorder_bus: can.BusABC | None = None
        self._recorder: can.Notifier | None = None
        self.legs = tuple(legs)
        #: Each leg's world (a one-leg bench: its one world, the unnamed leg "").
        self.worlds = {
            leg: SimWorld(
                lengths,
                params=world_params,
                calibration=_of_leg(calibration, leg),
                torque_constants=_of_leg(torque_constants, leg),
                ground=ground,
            )
            for leg in self.legs or ("",)
        }
        self.world = next(iter(self.worlds.values()))
        #: What the shared devices (scale, ESP32, operator) act on.
        self.shared: SimWorld | LegWorlds = LegWorlds(self.worlds) if self.legs else self.world
        self._check_fault_motors()
        self.ground_logs: list[GroundLog] = []
        self.ground_log: GroundLog | None = None
        if instant and scale_params is None:
            scale_params = ScaleParams(settle_time_constant_s=0.0)
        try:
            zero_pause_s = 0.0 if instant else legacy_zero_pause_s
            self.twins = {
                joint: Ak60Twin(
                    self.worlds[split_name(joint)[0]],
                    split_name(joint)[1],
                    motor_id,
                    protocol=protocol,
                    ranges=ranges,
                    zero_pause_s=zero_pause_s,
                )
                for joint, motor_id in self.motor_ids.items()
            }
            # The node's bus first: with the wire between processes, the node hosts it.
            node_bus = (
                CanHub(self.can_channel)
                if can_interface == UNIX_CAN_INTERFACE
                else open_bus(self.can_interface, self.can_channel)
            )
            self._closers.append(_BusCloser(node_bus))  # until the node owns it
            if candump_path is not None:
                self._record_candump(Path(candump_path))
            self.node = CanTwinNode(
                node_bus,
                list(self.twins.values()),
                reply_latency_s=reply_latency_s,
            )
            self._closers.append(self.node)
            self.scale = ScaleTwin(self.shared, scale_params)
            self._closers.append(self.scale)
            self.esp32 = Esp32Twin(self.shared, axes, instant=instant)
            self._closers.append(self.esp32)
            self.slcan: SlcanTwin | None = (
                SlcanTwin(self.can_channel, self.can_interface) if slcan else None
            )
            if self.slcan is not None:
                self._closers.append(self.slcan)
            self.operator = SimOperator(self.shared, self.scale)
        except BaseException:
            self.close()
            raise

    def _check_fault_motors(self) -> None:
        """A fault on a motor this bench does not have is refused before anything starts."""
        for fault in self.faults:
            if fault.name != "length_error" and fault.motor and fault.motor not in self.motor_ids:
                raise RigError(
                    f"fault {fault.text!r}: this bench has no motor {fault.motor}; motors: "
                    f"{', '.join(self.motor_ids)}"
                )

    def joint_world(self, motor: str) -> tuple[SimWorld, str]:
        """The world a motor's joint is in and its joint there: ``right.D`` -> (right, D)."""
        leg, joint = split_name(motor)
        return self.worlds[leg], joint

    def _record_candump(self, path: Path) -> None:
        """Log every frame of the channel, both directions, to ``path`` (a listener bus opened
        before the twins' sees them all)."""
        self._recorder_bus = self.open_bus()
        self._recorder = can.Notifier(self._recorder_bus, [can.Logger(path)], timeout=0.02)

    # ---- lifetime -----------------------------------------------------------------------
    def start(self) -> SimulatedBench:
        """Start every twin and arm the faults given at construction (times from now)."""
        if self._started:
            return self
        self._started = True
        for fault in self.faults:
            self._apply(fault, offset_s=self.world.now_s())
        self.node.start()
        self.scale.start()
        self.esp32.start()
        if self.slcan is not None:
            self.slcan.start()
        return self

    def __enter__(self) -> SimulatedBench:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop every thread, close every pty and bus (safe to call twice)."""
        if self._closed:
            return
        self._closed = True
        errors: list[BaseException] = []
        for closer in reversed(self._closers):
            try:
                closer.close()
            except Exception as err:  # close the rest, then report
                log.exception("closing %r failed", closer)
                errors.append(err)
        if self._recorder is not None:
            self._recorder.stop(timeout=2.0)  # also stops (flushes) the candump writer
        if self._recorder_bus is not None:
            self._recorder_bus.shutdown()
        if errors:
            raise errors[0]

    # ---- endpoints ----------------------------------------------------------------------
    @property
    def endpoints(self) -> BenchEndpoints:
        """Where a rig's drivers connect."""
        return BenchEndpoints(
            can_interface=self.can_interface,
            can_channel=self.can_channel,
            scale_port=self.scale.path,
            esp32_port=self.esp32.path,
            slcan_port=self.slcan.path if self.slcan is not None else None,
            motor_ids=dict(self.motor_ids),
            protocol=self.protocol,
        )

    @property
    def scale_port(self) -> str:
        """Path of the scale's pty."""
        return self.scale.path

    @property
    def esp32_port(self) -> str:
        """Path of the ESP32's pty."""
        return self.esp32.path

    @property
    def slcan_port(self) -> str | None:
        """Path of the slcan adapter's pty (with ``slcan=True``)."""
        return self.slcan.path if self.slcan is not None else None

    def log_ground(self, write: Writer) -> GroundLog:
        """Write the rail's state (``/sim/ground``) and its contact and slip events
        (``/run/event``) with ``write(topic, message, log_time_ns)`` while the bench runs."""
        if self.ground_log is None:
            for leg, world in self.worlds.items():
                ground_log = GroundLog(world, write, leg=leg)
                self._closers.append(ground_log)
                ground_log.start()
                self.ground_logs.append(ground_log)
            self.ground_log = self.ground_logs[0]
        return self.ground_log

    def open_bus(self) -> can.BusABC:
        """A new python-can bus on the motors' channel (the caller shuts it down)."""
        return open_bus(self.can_interface, self.can_channel)

    def counters(self) -> dict[str, Any]:
        """Frames seen, received and answered per motor, and the node's totals."""
        out: dict[str, Any] = {
            joint: {
                "seen": t.counters.seen,
                "received": t.counters.received,
                "replies": t.counters.replies,
                "ignored": t.counters.ignored,
                "by_kind": dict(t.counters.by_kind),
            }
            for joint, t in self.twins.items()
        }
        out["node"] = {
            "frames_seen": self.node.frames_seen,
            "error_frames_sent": self.node.error_frames_sent,
        }
        return out

    # ---- faults -------------------------------------------------------------------------
    def arm_fault(self, spec: str | Fault) -> Fault:
        """Apply a fault now; its time counts from now."""
        (fault,) = parse_faults([spec])
        self.faults.append(fault)
        self._apply(fault, offset_s=self.world.now_s())
        return fault

    def _apply(self, fault: Fault, offset_s: float) -> None:
        at_s = offset_s + fault.at_s
        motors = [fault.motor] if fault.motor else list(self.twins)
        _FAULT_ACTIONS[fault.name](self, fault.value, at_s, motors)

    def _weak_motor(self, value: float | None, at_s: float, motors: list[str]) -> None:
        for m in motors:
            world, joint = self.joint_world(m)
            world.set_weak(joint, float(value or 0.0))

    def _friction(self, value: float | None, at_s: float, motors: list[str]) -> None:
        for m in motors:
            world, joint = self.joint_world(m)
            world.set_friction(joint, float(value or 0.0))

    def _foot_friction(self, value: float | None, at_s: float, motors: list[str]) -> None:
        mu = float(value or 0.0)
        self.shared.set_foot_friction(mu, mu)

    def _torque_constant_error(self, value: float | None, at_s: float, motors: list[str]) -> None:
        for world in self.worlds.values():
            world.set_torque_constant_error(float(value or 1.0))

    def _length_error(self, value: float | None, at_s: float, links: list[str]) -> None:
        for world in self.worlds.values():
            world.set_length_error(links[0], float(value or 0.0))

    def _offset_error(self, value: float | None, at_s: float, motors: list[str]) -> None:
        world, joint = self.joint_world(motors[0])
        world.set_offset_error(joint, float(value or 0.0))

    def _motor_silent(self, value: float | None, at_s: float, motors: list[str]) -> None:
        self.twins[motors[0]].silent_from_s = at_s

    def _scale_disconnect(self, value: float | None, at_s: float, motors: list[str]) -> None:
        self.scale.disconnect_at_s = at_s

    def _bus_errors(self, value: float | None, at_s: float, motors: list[str]) -> None:
        self.node.schedule_error_burst(at_s, int(value or 1))

    def _over_temperature(self, value: float | None, at_s: float, motors: list[str]) -> None:
        world, joint = self.joint_world(motors[0])
        self._schedule(at_s, lambda: world.force_temperature(joint, 105.0))

    def _schedule(self, at_world_s: float, action: Callable[[], None]) -> None:
        delay = max(at_world_s - self.world.now_s(), 0.0)
        if delay == 0.0:
            action()
            return
        timer = threading.Timer(delay, action)
        timer.daemon = True
        timer.name = "sim-fault-timer"
        timer.start()
        self._closers.append(_TimerCloser(timer))


def _of_leg(per_motor: Mapping[str, object] | None, leg: str) -> Any:
    """A per-motor mapping (``left.A``) cut down to one leg's joints (``A``); None stays."""
    if per_motor is None:
        return None
    return {split_name(name)[1]: v for name, v in per_motor.items() if split_name(name)[0] == leg}


class _Closeable(Protocol):
    """What the bench closes when it closes: twins, the node, fault timers."""

    def close(self) -> None:
        """Stop and release (safe to call twice)."""


class _BusCloser:
    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus

    def close(self) -> None:
        self.bus.shutdown()


class _TimerCloser:
    def __init__(self, timer: threading.Timer) -> None:
        self.timer = timer

    def close(self) -> None:
        self.timer.cancel()
        self.timer.join(timeout=1.0)


#: What each fault of ``benchrig.sim.faults.FAULTS`` does to the bench: (value, time, motors).
_FAULT_ACTIONS: dict[str, Callable[[SimulatedBench, float | None, float, list[str]], None]] = {
    "weak_motor": SimulatedBench._weak_motor,
    "friction": SimulatedBench._friction,
    "foot_friction": SimulatedBench._foot_friction,
    "torque_constant_error": SimulatedBench._torque_constant_error,
    "length_error": SimulatedBench._length_error,
    "offset_error": SimulatedBench._offset_error,
    "motor_silent": SimulatedBench._motor_silent,
    "scale_disconnect": SimulatedBench._scale_disconnect,
    "bus_errors": SimulatedBench._bus_errors,
    "over_temperature": SimulatedBench._over_temperature,
}

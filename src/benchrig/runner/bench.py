"""The bench as the runner sees it: drivers built from a rig file, wired to the recorder.

The same construction serves the hardware and the simulated rig; only the endpoints (CAN
channel, serial ports) differ, and the simulated bench supplies those. Nothing here imports
``benchrig.sim``.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import can

from benchrig.devices import (
    Ak60Motor,
    AxisConfig,
    AxisStatus,
    CanDispatcher,
    Esp32Stage,
    ManualScale,
    MotorCommand,
    MotorLimits,
    MotorState,
    Scale,
    SerialScale,
    TappedBus,
    describe_frame,
    open_bus,
    ranges_for,
)
from benchrig.errors import BenchrigError
from benchrig.model import Calibration
from benchrig.protocol.bus_budget import bus_load
from benchrig.protocol.rig_schema import Rig
from benchrig.runner.operator import Ask, Operator, Prompt, as_operator
from benchrig.runner.safe_state import SafeStateReport, make_motors_safe

log = logging.getLogger(__name__)

__all__ = ["Ask", "Bench", "Operator", "Sink", "as_operator", "build_bench"]


class Sink(Protocol):
    """Where the bench's live data goes (the run's tee to the recorder and live views)."""

    def write(self, topic: str, message: dict[str, Any], log_time_ns: int | None = None) -> None:
        """Record one message."""

    def write_can(self, msg: can.Message, direction: str, bus: str) -> None:
        """Record one CAN frame."""

    def check(self) -> None:
        """Raise if the sink can no longer record (a full disk): a run that cannot be logged
        stops. A sink that cannot fail does nothing."""


@dataclass
class Bench:
    """Open drivers of one rig; ``close`` releases everything (safe to call twice)."""

    rig: Rig
    bus: TappedBus
    motors: dict[str, Ak60Motor]
    scale: Scale
    stage: Esp32Stage | None
    calibration: dict[str, Calibration]
    dispatcher: CanDispatcher | None = None
    _closers: list[Callable[[], None]] = field(default_factory=list)
    bus_name: str = "can"

    def error_frames(self) -> int:
        """Error frames the bus has carried since it opened."""
        return self.dispatcher.error_frames if self.dispatcher is not None else 0

    def make_safe(self) -> SafeStateReport:
        """Every motor's safe sequence, retried and verified (never raises)."""
        return make_motors_safe(self.motors)

    def wait_bus_quiet(self) -> bool:
        """Let the frames already received reach the log and the counters before closing (a
        bus still carrying traffic is waited for at most a second)."""
        return self.dispatcher.wait_quiet() if self.dispatcher is not None else True

    def can_counters(self) -> dict[str, dict[str, Any]]:
        """Per bus: frames ignored by reason, echoes, absorbed failures (for the log)."""
        if self.dispatcher is None:
            return {}
        counters = self.dispatcher.counters.as_dict()
        counters["tx_listener_errors"] = self.bus.listener_errors
        counters["planned_load"] = bus_load(self.rig).describe()
        return {self.bus_name: counters}

    def close(self) -> None:
        """Disable and detach the motors, close the scale, the stage and the bus."""
        errors: list[BaseException] = []
        for closer in reversed(self._closers):
            try:
                closer()
            except BenchrigError as err:
                log.error("closing the bench: %s", err)
                errors.append(err)
        self._closers.clear()
        if errors:
            raise errors[0]


def _motor_state_message(state: MotorState, calibration: Calibration) -> dict[str, Any]:
    return {
        "motor_id": state.motor_id,
        "position_rad": state.position_rad,
        "velocity_rad_s": state.velocity_rad_s,
        "current_a": state.current_a,
        "torque_nm": state.torque_nm,
        "temperature_c": state.temperature_c,
        "error": state.error,
        "error_name": state.error_name,
        "joint_angle_rad": calibration.link_angle(state.position_rad),
    }


def _motor_command_message(cmd: MotorCommand) -> dict[str, Any]:
    return {
        "motor_id": cmd.motor_id,
        "kind": cmd.kind,
        "position_rad": cmd.position_rad,
        "velocity_rad_s": cmd.velocity_rad_s,
        "kp": cmd.kp,
        "kd": cmd.kd,
        "torque_nm": cmd.torque_nm,
        "current_a": cmd.current_a,
    }


def build_bench(rig: Rig, sink: Sink, ask: Ask, endpoints: dict[str, Any] | None = None) -> Bench:
    """Open the bus, the motors, the scale and the stage of ``rig``, all wired to ``sink``.

    ``endpoints`` replaces ``channel``/``port`` values (``can_channel``, ``scale_port``,
    ``stage_port``): the simulated bench passes the ones it created.
    """
    endpoints = endpoints or {}
    closers: list[Callable[[], None]] = []
    try:
        bus_name = str(endpoints.get("can_channel", rig.can.channel))
        raw = open_bus(
            endpoints.get("can_interface", rig.can.interface),
            endpoints.get("can_channel", rig.can.channel),
            rig.can.bitrate,
            **rig.can.options,
        )
        bus = TappedBus(raw)
        closers.append(bus.shutdown)
        bus.add_tx_listener(lambda msg: sink.write_can(msg, "tx", bus_name))
        calibration = {name: m.calibration for name, m in rig.motor_models().items()}
        motors: dict[str, Ak60Motor] = {}
        for name, spec in rig.motors.items():
            cal = calibration[name]
            motor = Ak60Motor(
                bus,
                spec.id,
                name=name,
                protocol=spec.protocol,
                model=spec.model,
                ranges=ranges_for(spec.model, spec.protocol, **spec.ranges.overrides()),
                limits=MotorLimits(
                    spec.limits.current,
                    spec.limits.torque,
                    spec.limits.position,
                    spec.limits.temperature,
                ),
                torque_constant_nm_per_a=spec.torque_constant,
                reply_timeout_s=spec.reply_timeout,
                on_state=_state_writer(sink, name, cal),
                on_command=_command_writer(sink, name),
                on_event=_event_writer(sink, f"motor {name}"),
            )
            motors[name] = motor
            closers.append(motor.close)
        dispatcher = _tap_rx(bus, sink, bus_name)
        closers.append(dispatcher.release)
        scale = _scale(rig, sink, ask, endpoints)
        closers.append(scale.close)
        stage = _stage(rig, sink, endpoints)
        if stage is not None:
            closers.append(stage.close)
        return Bench(rig, bus, motors, scale, stage, calibration, dispatcher, closers, bus_name)
    except BaseException:
        for closer in reversed(closers):
            with contextlib.suppress(BenchrigError):
                closer()
        raise


def _state_writer(sink: Sink, name: str, cal: Calibration) -> Callable[[MotorState], None]:
    topic = f"/motor/{name}/state"
    return lambda state: sink.write(topic, _motor_state_message(state, cal))


def _command_writer(sink: Sink, name: str) -> Callable[[MotorCommand], None]:
    topic = f"/motor/{name}/command"

    def write(cmd: MotorCommand) -> None:
        # At the command's send time (a control loop logs its commands a little later).
        sent_ns = round(cmd.timestamp * 1e9) if cmd.timestamp > 0 else None
        sink.write(topic, _motor_command_message(cmd), sent_ns)

    return write


def _event_writer(sink: Sink, source: str) -> Callable[[str, str], None]:
    return lambda level, message: sink.write(
        "/run/event", {"level": level, "source": source, "message": message}
    )


def _tap_rx(bus: TappedBus, sink: Sink, bus_name: str) -> CanDispatcher:
    """Record every received frame, and the first ignored frame of each reason as an event;
    the bench holds the dispatcher until it closes."""
    dispatcher = CanDispatcher.acquire(bus)

    def tap(msg: Any, direction: str) -> None:
        if direction == "rx":
            sink.write_can(msg, direction, bus_name)

    event = _event_writer(sink, f"can {bus_name}")

    def first_ignored(reason: str, msg: Any) -> None:
        event(
            "warning",
            f"ignored a received frame ({reason}): {describe_frame(msg)}; further ignored "
            "frames are counted in the log's benchrig.can metadata",
        )

    dispatcher.add_tap(tap)
    dispatcher.on_first_ignored = first_ignored
    return dispatcher


def _scale(rig: Rig, sink: Sink, ask: Ask, endpoints: dict[str, Any]) -> Scale:
    def record(reading: Any) -> None:
        sink.write("/scale/sample", reading.as_dict())

    if rig.scale.kind == "manual":
        operator = as_operator(ask)
        return ManualScale(
            lambda text: operator.ask(Prompt(text, "read_scale", "reading")).text,
            on_sample=record,
        )
    port = str(endpoints.get("scale_port", rig.scale.port))
    return SerialScale(port, baudrate=rig.scale.baudrate, on_sample=record)


def _stage(rig: Rig, sink: Sink, endpoints: dict[str, Any]) -> Esp32Stage | None:
    if rig.stage is None:
        return None

    def record(status: AxisStatus) -> None:
        sink.write(
            f"/stage/{status.axis}/position",
            {
                "axis": status.axis,
                "position_mm": status.position_mm,
                "target_mm": status.target_mm,
                "moving": status.moving,
            },
        )

    axes = [
        AxisConfig(name, spec.steps_per_mm, spec.travel[0] * 1000.0, spec.travel[1] * 1000.0)
        for name, spec in rig.stage.axes.items()
    ]
    port = str(endpoints.get("stage_port", rig.stage.port))
    speeds = {name: spec.speed * 1000.0 for name, spec in rig.stage.axes.items()}
    return Esp32Stage(
        port,
        axes,
        baudrate=rig.stage.baudrate,
        reply_timeout_s=rig.stage.reply_timeout,
        speeds_mm_s=speeds,
        on_status=record,
    )

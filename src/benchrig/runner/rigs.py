"""Open a rig for a run: the hardware as the rig file says, or the simulated bench.

The only runtime module that imports ``benchrig.sim``: for a rig with ``simulated: true`` it
starts the twins (motors on a virtual CAN channel, scale and ESP32 on ptys), then builds the
very same drivers on their endpoints. Prompts go to the simulated operator, who does the
physical part (clamps the foot, moves links by hand) and answers. What the twins cannot
represent is refused (``RigError``) before anything starts.
"""

from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

from benchrig.errors import BenchrigError, RigError, did_you_mean
from benchrig.protocol.loader import Loaded
from benchrig.protocol.rig_schema import Rig
from benchrig.runner.bench import Ask, Bench, Sink, build_bench

if TYPE_CHECKING:
    from benchrig.devices import AxisConfig
    from benchrig.sim import SimOperator, SimulatedBench, WorldParams

log = logging.getLogger(__name__)

#: Keys of a rig file's ``sim`` section that are not ``WorldParams``.
SIM_KEYS_BESIDE_WORLD = ("reply_latency_s", "scale", "ground")
#: The twins' reply latency when the rig file's ``sim`` section does not give one (s).
DEFAULT_REPLY_LATENCY_S = 2e-4


@dataclass
class RigSession:
    """An open rig: the bench the runner drives, and the twins behind it when simulated."""

    bench: Bench
    ask: Ask
    sim: SimulatedBench | None = None

    def frames_seen(self) -> int | None:
        """Frames the twins' CAN node saw (simulated rigs only)."""
        if self.sim is None:
            return None
        return int(self.sim.counters()["node"]["frames_seen"])

    def close(self) -> None:
        """Close the drivers, then the twins (safe to call twice)."""
        try:
            self.bench.close()
        finally:
            if self.sim is not None:
                self.sim.close()


class SimulatedOperatorAsk:
    """Prompts answered by the twin operator, who performs the action they name."""

    answered_by = "simulated-operator"

    def __init__(self, operator: SimOperator) -> None:
        self.operator = operator

    def __call__(self, text: str, action: str | None) -> str:
        if action is None:
            return str(self.operator.ask(text))
        name, _, rest = action.partition(" ")
        params: dict[str, float] = {}
        for item in rest.split():
            key, _, value = item.partition("=")
            params[key] = float(value)
        return str(self.operator.perform(name, **params))


def sim_world_params(rig: Rig) -> WorldParams:
    """The twin's physical parameters: the rig file's ``sim`` section over the defaults."""
    from benchrig.sim import WorldParams

    given = dict(rig.sim or {})
    world_keys = {f.name for f in fields(WorldParams)}
    unknown = sorted(set(given) - world_keys - set(SIM_KEYS_BESIDE_WORLD))
    if unknown:
        raise RigError(
            f"rig file sim section: unknown parameter {unknown[0]!r}"
            f"{did_you_mean(unknown[0], world_keys)}; parameters: "
            f"{', '.join(sorted(world_keys))}, {', '.join(SIM_KEYS_BESIDE_WORLD)}"
        )
    values = {k: v for k, v in given.items() if k in world_keys}
    values.setdefault("scale_sign", rig.scale.sign)
    try:
        return WorldParams(**values)
    except TypeError as err:
        raise RigError(f"rig file sim section: {err}") from err


def sim_torque_constants(rig: Rig) -> dict[str, float] | None:
    """The twin firmware's torque constant per motor: the rig file's, unless its ``sim``
    section sets one for both (``torque_constant_nm_per_a``)."""
    if "torque_constant_nm_per_a" in (rig.sim or {}):
        return None
    return {name: m.torque_constant for name, m in rig.motors.items()}


def open_rig(rig: Loaded[Rig], sink: Sink, ask: Ask, sim_faults: list[str]) -> RigSession:
    """Open ``rig``'s devices (starting the twins first for a simulated rig)."""
    spec = rig.model
    if spec.simulated:
        return _open_simulated(spec, sink, sim_faults)
    if sim_faults:
        raise RigError("--sim-fault is for the simulated rig; this rig is hardware")
    return RigSession(build_bench(spec, sink, ask), ask)


def _sim_protocol(spec: Rig) -> str:
    protocols = {m.protocol for m in spec.motors.values()}
    if len(protocols) != 1:
        raise RigError("the simulated rig runs both motors on one protocol variant")
    return protocols.pop()


def _sim_axes(spec: Rig) -> dict[str, AxisConfig]:
    from benchrig.devices import AxisConfig

    if spec.stage is None:
        return {}
    return {
        name: AxisConfig(name, a.steps_per_mm, a.travel[0] * 1000.0, a.travel[1] * 1000.0)
        for name, a in spec.stage.axes.items()
    }


def _open_simulated(spec: Rig, sink: Sink, sim_faults: list[str]) -> RigSession:
    """Start the twins of ``spec``, then build the drivers on their endpoints."""
    from benchrig.model import LinkLengths
    from benchrig.sim import SimulatedBench
    from benchrig.sim.ground import ground_params

    models = spec.motor_models()
    sim = SimulatedBench(
        protocol=_sim_protocol(spec),
        lengths=LinkLengths(**spec.geometry),
        motor_ids={name: m.id for name, m in spec.motors.items()},
        faults=sim_faults,
        world_params=sim_world_params(spec),
        calibration={name: model.calibration for name, model in models.items()},
        torque_constants=sim_torque_constants(spec),
        axes=_sim_axes(spec),
        reply_latency_s=float((spec.sim or {}).get("reply_latency_s", DEFAULT_REPLY_LATENCY_S)),
        ground=ground_params((spec.sim or {}).get("ground")),
    )
    try:
        sim.start()
        sim.log_ground(sink.write)
        endpoints = {
            "can_channel": sim.can_channel,
            "scale_port": sim.scale_port,
            "stage_port": sim.esp32_port,
        }
        operator_ask = SimulatedOperatorAsk(sim.operator)
        bench = build_bench(spec, sink, operator_ask, endpoints)
    except BaseException:
        with contextlib.suppress(BenchrigError):
            sim.close()
        raise
    return RigSession(bench, operator_ask, sim)

"""Open a rig for a run: the hardware as the rig file says, or the simulated bench.

The only runtime module that imports ``benchrig.sim``: for a rig with ``simulated: true`` it
starts the twins (motors on a virtual CAN channel, scale and ESP32 on ptys), then builds the
very same drivers on their endpoints. Prompts go to the simulated operator, who does the
physical part (clamps the foot, moves links by hand) and answers.
"""

from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass
from typing import Any

from benchrig.errors import BenchrigError, RigError
from benchrig.protocol.loader import Loaded
from benchrig.protocol.rig_schema import Rig
from benchrig.runner.bench import Ask, Bench, Sink, build_bench

log = logging.getLogger(__name__)


@dataclass
class RigSession:
    """An open rig: the bench the runner drives, and the twins behind it when simulated."""

    bench: Bench
    ask: Ask
    sim: Any | None = None  # benchrig.sim.SimulatedBench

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

    def __init__(self, operator: Any) -> None:
        self.operator = operator

    def __call__(self, text: str, action: str | None) -> str:
        if action is None:
            return str(self.operator.ask(text))
        name, _, rest = action.partition(" ")
        params: dict[str, Any] = {}
        for item in rest.split():
            key, _, value = item.partition("=")
            params[key] = float(value)
        return str(self.operator.perform(name, **params))


def sim_world_params(rig: Rig) -> Any:
    """The twin's physical parameters: the rig file's ``sim`` section over the defaults."""
    from dataclasses import fields

    from benchrig.sim import WorldParams

    given = dict(rig.sim or {})
    world_keys = {f.name for f in fields(WorldParams)}
    unknown = sorted(set(given) - world_keys - {"reply_latency_s", "scale"})
    if unknown:
        import difflib

        hint = difflib.get_close_matches(unknown[0], sorted(world_keys), n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise RigError(
            f"rig file sim section: unknown parameter {unknown[0]!r}{tip}; "
            f"parameters: {', '.join(sorted(world_keys))}, reply_latency_s"
        )
    values = {k: v for k, v in given.items() if k in world_keys}
    values.setdefault("scale_sign", rig.scale.sign)
    kts = {m.torque_constant for m in rig.motors.values()}
    values.setdefault("torque_constant_nm_per_a", kts.pop() if len(kts) == 1 else 0.78)
    try:
        return WorldParams(**values)
    except TypeError as err:
        raise RigError(f"rig file sim section: {err}") from err


def open_rig(rig: Loaded[Rig], sink: Sink, ask: Ask, sim_faults: list[str]) -> RigSession:
    """Open ``rig``'s devices (starting the twins first for a simulated rig)."""
    spec = rig.model
    if not spec.simulated:
        if sim_faults:
            raise RigError("--sim-fault is for the simulated rig; this rig is hardware")
        return RigSession(build_bench(spec, sink, ask), ask)
    from benchrig.devices import AxisConfig
    from benchrig.model import LinkLengths
    from benchrig.sim import Calibration, SimulatedBench

    protocols = {m.protocol for m in spec.motors.values()}
    if len(protocols) != 1:
        raise RigError("the simulated rig runs both motors on one protocol variant")
    axes = {}
    if spec.stage is not None:
        axes = {
            name: AxisConfig(name, a.steps_per_mm, a.travel[0] * 1000.0, a.travel[1] * 1000.0)
            for name, a in spec.stage.axes.items()
        }
    sim = SimulatedBench(
        protocol=protocols.pop(),
        lengths=LinkLengths(**spec.geometry),
        motor_ids={name: m.id for name, m in spec.motors.items()},
        faults=sim_faults,
        world_params=sim_world_params(spec),
        calibration={
            name: Calibration(m.calibration.offset, m.calibration.direction)
            for name, m in spec.motors.items()
        },
        axes=axes,
        reply_latency_s=float((spec.sim or {}).get("reply_latency_s", 2e-4)),
    )
    try:
        sim.start()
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

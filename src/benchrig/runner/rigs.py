"""Open a rig for a run: the hardware as the rig file says, or the simulated bench.

The only runtime module that imports ``benchrig.sim``: for a rig with ``simulated: true`` it
starts the twins (motors on a virtual CAN channel, scale and ESP32 on ptys), then builds the
very same drivers on their endpoints. Prompts go to the simulated operator, who does the
physical part (clamps the foot, moves links by hand) and answers; in a rehearsal (``--rehearse``,
or a simulated rig whose file says ``operator: null``) they go to the person instead, who is
shown what the twin's scale display shows, and the twin does the physical part once they
confirm. What the twins cannot represent is refused (``RigError``) before anything starts.
"""

from __future__ import annotations

import contextlib
import logging
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any

from benchrig.errors import BenchrigError, RigError, did_you_mean
from benchrig.protocol.loader import Loaded
from benchrig.protocol.rig_schema import Rig
from benchrig.runner.bench import Ask, Bench, Sink, build_bench
from benchrig.runner.operator import Answer, Operator, Prompt, as_operator

if TYPE_CHECKING:
    from benchrig.devices import AxisConfig, MitRanges
    from benchrig.sim import ScaleParams, ScaleTwin, SimOperator, SimulatedBench, WorldParams
    from benchrig.sim.host import RoomOperator, RoomScale, SimRoom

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
    sim: SimulatedBench | SimRoom | None = None
    rehearsal: bool = False  # a person answers the prompts of a simulated rig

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


#: Actions the twin's operator performs physically once a prompt is answered.
PHYSICAL_ACTIONS = ("clamp", "release", "set_lengths")


def _action(action: str) -> tuple[str, dict[str, float], set[str]]:
    """``set_lengths B=0.15 C=0.15`` -> name, numeric parameters, bare flags (``peak``)."""
    name, _, rest = action.partition(" ")
    params: dict[str, float] = {}
    flags: set[str] = set()
    for item in rest.split():
        key, equals, value = item.partition("=")
        if equals:
            params[key] = float(value)
        else:
            flags.add(key)
    return name, params, flags


class SimulatedOperatorAsk:
    """Prompts answered by the twin operator, who performs the action they name and reads the
    scale's display once it has settled, as a person would."""

    answered_by = "simulated-operator"

    def __init__(self, operator: SimOperator | RoomOperator) -> None:
        self.operator = operator

    def ask(self, prompt: Prompt) -> Answer:
        """Do the prompt's action (or read the display) and answer."""
        if prompt.action is None:
            text = self.operator.ask(prompt.text) if prompt.expects == "reading" else "ok"
            return Answer(text, self.answered_by)
        name, params, flags = _action(prompt.action)
        if name == "read_scale":
            return Answer(self.operator.read_scale(peak="peak" in flags), self.answered_by)
        return Answer(str(self.operator.perform(name, **params)), self.answered_by)


class RehearsalOperator:
    """A person at the twin: every prompt goes to them (a reading with what the twin's display
    shows), and the twin's operator does the physical part once they confirm."""

    def __init__(
        self, person: Operator, twin: SimOperator | RoomOperator, scale: ScaleTwin | RoomScale
    ) -> None:
        self.person = person
        self.twin = twin
        self.scale = scale

    def ask(self, prompt: Prompt) -> Answer:
        """The person's answer; the twin clamps, releases or moves links after it."""
        if prompt.action is None:
            return self.person.ask(prompt)
        name, params, flags = _action(prompt.action)
        if name == "read_scale":
            peak = "peak" in flags
            display = lambda: self.scale.display(peak=peak).describe()  # noqa: E731
            return self.person.ask(replace(prompt, display=display))
        if name not in PHYSICAL_ACTIONS:
            return self.person.ask(prompt)
        rehearsed = f"{prompt.text}\n(rehearsal: once you confirm, the twin does it: {name})"
        answer = self.person.ask(replace(prompt, text=rehearsed))
        self.twin.perform(name, **params)
        return answer


def rehearses(spec: Rig, rehearse: bool) -> bool:
    """A person answers a simulated rig's prompts: ``--rehearse``, or its file says
    ``operator: null`` (nobody simulated)."""
    if not spec.simulated:
        return False
    return rehearse or ("operator" in spec.model_fields_set and spec.operator is None)


def sim_world_params(rig: Rig) -> WorldParams:
    """The twin's physical parameters: the rig file's ``sim`` section over the defaults."""
    from benchrig.sim import WorldParams

    given = dict(rig.sim or {})
    world_keys = {f.name for f in fields(WorldParams)}
    _refuse_unknown("sim", given, world_keys, SIM_KEYS_BESIDE_WORLD)
    values = {k: v for k, v in given.items() if k in world_keys}
    values.setdefault("scale_sign", rig.scale.sign)
    if rig.supply is not None:  # the twin's supply is the rig's, unless its sim section says
        values.setdefault("supply_voltage_v", rig.supply.voltage)
        values.setdefault("bus_current_limit_a", rig.supply.current_limit)
        values.setdefault("phase_resistance_ohm", rig.supply.phase_resistance)
        values.setdefault("driver_quiescent_w", rig.supply.quiescent_power)
    try:
        return WorldParams(**values)
    except TypeError as err:
        raise RigError(f"rig file sim section: {err}") from err


def sim_scale_params(rig: Rig) -> ScaleParams:
    """The twin indicator's display: the rig's scale resolution, under the rig file's
    ``sim.scale`` section (``settle_time_constant_s``, ``noise_n``, ``resolution_kg`` ...)."""
    from benchrig.devices.scale_format import STANDARD_GRAVITY_M_S2
    from benchrig.sim import ScaleParams

    given = (rig.sim or {}).get("scale") or {}
    if not isinstance(given, dict):
        raise RigError("rig file sim.scale: expected a mapping of indicator parameters")
    _refuse_unknown("sim.scale", given, {f.name for f in fields(ScaleParams)})
    values = {"resolution_kg": rig.scale.resolution / STANDARD_GRAVITY_M_S2, **given}
    try:
        return ScaleParams(**values)
    except TypeError as err:
        raise RigError(f"rig file sim.scale section: {err}") from err


def _refuse_unknown(
    section: str, given: dict[str, object], known: set[str], beside: tuple[str, ...] = ()
) -> None:
    """``RigError`` naming the first key of a rig file's ``section`` that is no parameter."""
    unknown = sorted(set(given) - known - set(beside))
    if unknown:
        raise RigError(
            f"rig file {section} section: unknown parameter {unknown[0]!r}"
            f"{did_you_mean(unknown[0], known)}; "
            f"parameters: {', '.join([*sorted(known), *beside])}"
        )


def sim_torque_constants(rig: Rig) -> dict[str, float] | None:
    """The twin firmware's torque constant per motor: the rig file's, unless its ``sim``
    section sets one for both (``torque_constant_nm_per_a``)."""
    if "torque_constant_nm_per_a" in (rig.sim or {}):
        return None
    return {name: m.torque_constant for name, m in rig.motors.items()}


def open_rig(
    rig: Loaded[Rig],
    sink: Sink,
    ask: Ask,
    sim_faults: list[str],
    rehearse: bool = False,
    in_process: bool = True,
) -> RigSession:
    """Open ``rig``'s devices (starting the twins first for a simulated rig); ``rehearse``:
    ``ask`` (a person) answers a simulated rig's prompts instead of the twin's operator."""
    spec = rig.model
    if spec.simulated:
        person = ask if rehearses(spec, rehearse) else None
        return _open_simulated(spec, sink, sim_faults, person, in_process)
    if sim_faults:
        raise RigError("--sim-fault is for the simulated rig; this rig is hardware")
    return RigSession(build_bench(spec, sink, ask), ask)


def _all(spec: Rig) -> str:
    """``both`` of a leg's two motors, ``all its`` of a rig with legs."""
    return "both" if len(spec.motors) == 2 else "all its"


def _sim_protocol(spec: Rig) -> str:
    protocols = {m.protocol for m in spec.motors.values()}
    if len(protocols) != 1:
        raise RigError(f"the simulated rig runs {_all(spec)} motors on one protocol variant")
    return protocols.pop()


def _sim_ranges(spec: Rig) -> MitRanges | None:
    """The twins' MIT ranges: the rig file's overrides (the twins play one firmware)."""
    from benchrig.devices import ranges_for

    overrides = {name: m.ranges.overrides() for name, m in spec.motors.items()}
    if not any(overrides.values()):
        return None
    ranges = {ranges_for(m.model, m.protocol, **overrides[n]) for n, m in spec.motors.items()}
    if len(ranges) != 1:
        raise RigError(f"the simulated rig runs {_all(spec)} motors on the same MIT ranges")
    return ranges.pop()


def _sim_axes(spec: Rig) -> dict[str, AxisConfig]:
    from benchrig.devices import AxisConfig

    if spec.stage is None:
        return {}
    return {
        name: AxisConfig(name, a.steps_per_mm, a.travel[0] * 1000.0, a.travel[1] * 1000.0)
        for name, a in spec.stage.axes.items()
    }


def _open_simulated(
    spec: Rig, sink: Sink, sim_faults: list[str], person: Ask | None, in_process: bool = True
) -> RigSession:
    """Start the twins of ``spec`` (in a process of their own unless ``in_process``), then
    build the drivers on their endpoints; prompts go to the twin's operator, or to ``person``
    rehearsing."""
    from benchrig.model import LinkLengths
    from benchrig.sim import SimulatedBench
    from benchrig.sim.ground import ground_params
    from benchrig.sim.host import SimRoom

    models = spec.motor_models()
    latency_s = float((spec.sim or {}).get("reply_latency_s", DEFAULT_REPLY_LATENCY_S))
    options: dict[str, Any] = {
        "protocol": _sim_protocol(spec),
        "ranges": _sim_ranges(spec),
        "lengths": LinkLengths(**spec.geometry),
        "motor_ids": {name: m.id for name, m in spec.motors.items()},
        "faults": sim_faults,
        "world_params": sim_world_params(spec),
        "calibration": {name: model.calibration for name, model in models.items()},
        "torque_constants": sim_torque_constants(spec),
        "axes": _sim_axes(spec),
        "reply_latency_s": latency_s,
        "scale_params": sim_scale_params(spec),
        "ground": ground_params((spec.sim or {}).get("ground")),
        "legs": spec.leg_names(),
    }
    sim: SimulatedBench | SimRoom = SimulatedBench(**options) if in_process else SimRoom(**options)
    try:
        sim.start()
        sim.log_ground(sink.write)
        ends = sim.endpoints
        endpoints = {
            "can_interface": ends.can_interface,
            "can_channel": ends.can_channel,
            "scale_port": ends.scale_port,
            "stage_port": ends.esp32_port,
        }
        operator: Operator = SimulatedOperatorAsk(sim.operator)
        if person is not None:
            operator = RehearsalOperator(as_operator(person), sim.operator, sim.scale)
        bench = build_bench(spec, sink, operator, endpoints)
    except BaseException:
        with contextlib.suppress(BenchrigError):
            sim.close()
        raise
    return RigSession(bench, operator, sim, rehearsal=person is not None)

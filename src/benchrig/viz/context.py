"""What the views need to know about a run beyond its messages, from its plan.

Live, the runner hands the sink the plan (``Plan.to_json_dict()``); from a log, the same dict is
the ``plan.json`` attachment (or, for a log without it, the ``model`` metadata record). Both
give one ``RunContext``: the scale's sign, the calibration, the geometries and the foot targets.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from benchrig.errors import GeometryError
from benchrig.model import LINK_NAMES, LinkLengths
from benchrig.record import BenchLog

log = logging.getLogger(__name__)

#: The leg's driven motors (links A and D), always drawn in this order.
LEG_MOTORS: tuple[str, str] = ("A", "D")


class HasJsonDict(Protocol):
    """A plan object (``benchrig.protocol.plan.Plan``) without importing it."""

    def to_json_dict(self) -> dict[str, Any]:
        """The plan as plain JSON data."""
        ...


PlanLike = Mapping[str, Any] | HasJsonDict


@dataclass(frozen=True)
class Calibration:
    """``q_link = offset_rad + direction * motor_position_rad`` for one motor."""

    offset_rad: float
    direction: float

    def link_angle(self, motor_position_rad: Any) -> Any:
        """Link angle(s) of motor position(s), rad."""
        return self.offset_rad + self.direction * motor_position_rad


@dataclass(frozen=True)
class StepTarget:
    """Where a step sends the foot: a pose's target, or a walk's stance start and end."""

    foot_m: tuple[float, float]
    stance_end_m: tuple[float, float] | None = None


@dataclass(frozen=True)
class RunContext:
    """The plan facts the views use; every field has a safe default for a run without a plan."""

    protocol: str = ""
    motors: tuple[str, ...] = LEG_MOTORS
    scale_sign: float = 1.0
    calibration: dict[str, Calibration] = field(default_factory=dict)
    configurations: dict[str, LinkLengths] = field(default_factory=dict)
    targets: dict[int, StepTarget] = field(default_factory=dict)

    @classmethod
    def from_plan(cls, plan: PlanLike | None) -> RunContext:
        """From a plan object or its JSON dict (None: the defaults)."""
        if plan is None:
            return cls()
        data: Mapping[str, Any]
        data = plan if isinstance(plan, Mapping) else plan.to_json_dict()
        calibration = _calibration(data.get("calibration"))
        motors = tuple(dict.fromkeys([*LEG_MOTORS, *calibration]))
        return cls(
            protocol=str(data.get("protocol") or ""),
            motors=motors,
            scale_sign=_sign(data.get("scale_sign")),
            calibration=calibration,
            configurations={
                str(c["name"]): lengths
                for c in data.get("configurations") or []
                if isinstance(c, Mapping) and (lengths := _lengths(c.get("lengths"))) is not None
            },
            targets=_targets(data.get("steps") or []),
        )

    @classmethod
    def from_log(cls, bench_log: BenchLog) -> RunContext:
        """From the log's ``plan.json`` attachment, else its ``model`` metadata record."""
        attachment = bench_log.attachments.get("plan.json")
        if attachment is not None:
            try:
                plan = json.loads(attachment.data)
            except ValueError as err:
                log.warning("%s: plan.json is not JSON (%s): no foot targets", bench_log.path, err)
            else:
                if isinstance(plan, Mapping):
                    return cls.from_plan(plan)
        model = bench_log.metadata.get("model", {})
        plan_like: dict[str, Any] = {
            "protocol": bench_log.metadata.get("benchrig", {}).get("protocol_name", "")
        }
        for key in ("calibration", "configurations"):
            try:
                plan_like[key] = json.loads(model.get(key, "null"))
            except ValueError:
                plan_like[key] = None
        if isinstance(plan_like.get("configurations"), Mapping):
            plan_like["configurations"] = [
                {"name": name, "lengths": lengths}
                for name, lengths in plan_like["configurations"].items()
            ]
        plan_like["scale_sign"] = model.get("scale_sign")
        return cls.from_plan(plan_like)


def _sign(value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return 1.0
    return -1.0 if number < 0 else 1.0


def _calibration(value: Any) -> dict[str, Calibration]:
    if not isinstance(value, Mapping):
        return {}
    found: dict[str, Calibration] = {}
    for motor, entry in value.items():
        if not isinstance(entry, Mapping):
            continue
        try:
            offset, direction = float(entry["offset_rad"]), float(entry["direction"])
        except (KeyError, TypeError, ValueError):
            continue
        if math.isfinite(offset) and direction in (-1.0, 1.0):
            found[str(motor)] = Calibration(offset, direction)
    return found


def _lengths(value: Any) -> LinkLengths | None:
    if not isinstance(value, Mapping):
        return None
    try:
        return LinkLengths(**{name: float(value[name]) for name in LINK_NAMES})
    except (KeyError, TypeError, ValueError, GeometryError):
        return None


def _point(value: Any) -> tuple[float, float] | None:
    if isinstance(value, list | tuple) and len(value) == 2:
        try:
            x, y = float(value[0]), float(value[1])
        except (TypeError, ValueError):
            return None
        if math.isfinite(x) and math.isfinite(y):
            return x, y
    return None


def _targets(steps: Any) -> dict[int, StepTarget]:
    targets: dict[int, StepTarget] = {}
    for step in steps:
        if not isinstance(step, Mapping) or not isinstance(step.get("params"), Mapping):
            continue
        params, index = step["params"], step.get("index")
        if not isinstance(index, int):
            continue
        if step.get("kind") == "pose" and isinstance(params.get("pose"), Mapping):
            foot = _point(params["pose"].get("foot_m"))
            if foot is not None:
                targets[index] = StepTarget(foot)
        elif step.get("kind") == "follow_path":
            start, end = _point(params.get("stance_start_m")), _point(params.get("stance_end_m"))
            if start is not None:
                targets[index] = StepTarget(start, end)
    return targets

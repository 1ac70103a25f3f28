"""What the views need to know about a run beyond its messages, from its plan.

Live, the runner hands the sink the ``Plan``; from a log, ``benchrig.plan.read_plan`` reads its
``plan.json`` attachment (or, for a log without one, ``read_model_record`` its ``model``
metadata record): the same reader as the report's, so bad plan data is the same ``LogError``.
Both give one ``RunContext``: the scale's sign, the calibration, the geometries and the foot
targets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from benchrig.model import Calibration, LinkLengths
from benchrig.plan import (
    MODEL_RECORD,
    MOTORS,
    PLAN_ATTACHMENT,
    FollowPathStep,
    Plan,
    PlanStep,
    Point,
    PoseStep,
    read_model_record,
    read_plan,
)
from benchrig.record import BenchLog

#: The leg's driven motors (links A and D), always drawn in this order.
LEG_MOTORS: tuple[str, str] = MOTORS


@dataclass(frozen=True)
class StepTarget:
    """Where a step sends the foot: a pose's target, or a walk's stance start and end."""

    foot_m: Point
    stance_end_m: Point | None = None


@dataclass(frozen=True)
class RunContext:
    """The plan facts the views use; every field has a safe default for a run without a plan."""

    protocol: str = ""
    motors: tuple[str, ...] = LEG_MOTORS
    scale_sign: float = 1.0
    calibration: dict[str, Calibration] = field(default_factory=dict)
    configurations: dict[str, LinkLengths] = field(default_factory=dict)
    targets: dict[int, StepTarget] = field(default_factory=dict)
    legs: tuple[str, ...] = ("",)  # a rig with legs: their names ("": the one leg)

    @classmethod
    def from_plan(cls, plan: Plan | Mapping[str, Any] | None, source: str = "plan") -> RunContext:
        """From a plan, or its JSON data (read by ``read_plan``; None: the defaults)."""
        if plan is None:
            return cls()
        if not isinstance(plan, Plan):
            plan = read_plan(plan, source)
        return cls(
            protocol=plan.protocol,
            motors=_motors(plan.calibration),
            scale_sign=float(plan.scale_sign),
            calibration=dict(plan.calibration),
            configurations={c.name: c.lengths for c in plan.configurations},
            targets=_targets(plan.steps),
            legs=plan.leg_names,
        )

    @classmethod
    def from_log(cls, bench_log: BenchLog) -> RunContext:
        """From the log's ``plan.json`` attachment, else its ``model`` metadata record."""
        source = str(bench_log.path)
        attachment = bench_log.attachments.get(PLAN_ATTACHMENT)
        if attachment is not None:
            return cls.from_plan(read_plan(attachment.data, source))
        protocol = bench_log.metadata.get("benchrig", {}).get("protocol_name", "")
        record = bench_log.metadata.get(MODEL_RECORD)
        if record is None:
            return cls(protocol=protocol)
        model = read_model_record(record, protocol, source)
        return cls(
            protocol=model.protocol,
            motors=_motors(model.calibration),
            scale_sign=float(model.scale_sign),
            calibration=dict(model.calibration),
            configurations=dict(model.configurations),
        )


def _motors(calibration: Mapping[str, Calibration]) -> tuple[str, ...]:
    """The leg's motors first, then any other calibrated motor."""
    return tuple(dict.fromkeys([*LEG_MOTORS, *calibration]))


def _targets(steps: Sequence[PlanStep]) -> dict[int, StepTarget]:
    """The foot target of every step that moves the foot to one."""
    targets: dict[int, StepTarget] = {}
    for step in steps:
        match step:
            case PoseStep():
                targets[step.index] = StepTarget(step.params.pose.foot_m)
            case FollowPathStep():
                targets[step.index] = StepTarget(
                    step.params.stance_start_m, step.params.stance_end_m
                )
    return targets

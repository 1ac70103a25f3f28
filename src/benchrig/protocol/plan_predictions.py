"""The planner's predictions: the stance a pose starts (both ends, found resolution-converged),
each pose's sensitivity to a foot error, and each current ramp's predicted scale reading with its
uncertainty at the stance's start and at its other end.

Kept apart from the planner's walk (``benchrig.protocol.planner``) so the walk stays a walk: this
module only computes, with ``benchrig.model`` and the rig's budget, and caches what repeats.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from benchrig.forked import core_free
from benchrig.model import (
    LinkLengths,
    MotorModel,
    Stance,
    best_stance,
    inverse_kinematics,
    jacobian,
    max_force_per_nm,
    relative_sensitivity_per_m,
)
from benchrig.plan import (
    MOTORS,
    EndPrediction,
    PlannedPose,
    PlanUncertainty,
    Point,
    StanceInfo,
    planned_state,
    predict_planned,
    stance_sweep,
)
from benchrig.protocol import schema as spec
from benchrig.protocol.stance_cache import StancePrefetch, cached_stance


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def pose_sensitivity_per_mm(lengths: LinkLengths, foot: Point, mode: str) -> float | None:
    """Relative change of the predicted force per mm of foot error at ``foot`` (worst way)."""
    value = float(relative_sensitivity_per_m(lengths, foot[0], foot[1], mode)) * 1e-3
    return _finite(value)


def stance_info(
    stance: Stance, target: spec.StanceStart, kappa_max: float, clearance_m: float
) -> StanceInfo:
    """What plan.json records of a stance: both ends and the settings it was found with."""
    return StanceInfo(
        y_m=stance.y_m,
        x_start_m=stance.x_start_m,
        x_end_m=stance.x_end_m,
        mean_fx_per_nm=stance.mean_fx_per_nm,
        direction=target.direction,
        clearance_m=clearance_m,
        kappa_max=kappa_max,
        resolution_m=target.resolution,
        refined=stance.refined,
        start_max_fx_per_nm=_finite(stance.start_fx_per_nm),
        end_max_fx_per_nm=_finite(stance.end_fx_per_nm),
        start_sensitivity_per_mm=_finite(stance.start_sensitivity_per_mm),
        end_sensitivity_per_mm=_finite(stance.end_sensitivity_per_mm),
    )


@dataclass(frozen=True)
class RampPrediction:
    """A ramp's predicted scale reading (N) with its standard uncertainty, and at the other end
    of the stance its pose starts (None: the pose starts no stance)."""

    scale_n: float
    u_n: float
    other_end: EndPrediction | None


#: What ``PlanPredictor.stance`` is asked: target, lengths, mode, ceiling, clearance.
StanceRequest = tuple[spec.StanceStart, LinkLengths, str, float, float]


def _stance_search(
    target: spec.StanceStart, lengths: LinkLengths, mode: str, kappa_max: float, clearance_m: float
) -> tuple[tuple[object, ...], Callable[[], Stance]]:
    """The cache inputs of a stance and the search that finds it."""
    sweep = stance_sweep(target.direction)
    inputs = (lengths, target.stride, target.resolution, mode, sweep)

    def search() -> Stance:
        return best_stance(
            *inputs, kappa_max=kappa_max, clearance_m=clearance_m, friction=target.friction
        )

    return (*inputs, kappa_max, clearance_m, target.friction), search


@dataclass
class PlanPredictor:
    """Stances and ramp predictions for one plan, each computed once."""

    motors: Mapping[str, MotorModel]
    scale_sign: int
    uncertainty: PlanUncertainty
    _stances: dict[tuple[object, ...], Stance] = field(default_factory=dict)
    _ramps: dict[tuple[object, ...], RampPrediction] = field(default_factory=dict)
    _ahead: StancePrefetch = field(default_factory=StancePrefetch)

    def stance(
        self,
        target: spec.StanceStart,
        lengths: LinkLengths,
        mode: str,
        kappa_max: float,
        clearance_m: float,
    ) -> Stance:
        """The best stance (``benchrig.model.best_stance``, refined under the ceiling);
        ``UnreachablePose`` when none fits."""
        key = (lengths, target, mode, kappa_max, clearance_m)
        if key not in self._stances:
            inputs, compute = _stance_search(target, lengths, mode, kappa_max, clearance_m)
            self._stances[key] = cached_stance(inputs, compute, self._ahead)
        return self._stances[key]

    def search_ahead(self, requests: Sequence[StanceRequest]) -> None:
        """Start the searches of stances ``stance`` will be asked for after the first one
        (which is the caller's to search meanwhile) on other cores, if one is free."""
        if not core_free():
            return
        for request in list(dict.fromkeys(requests))[1:]:
            self._ahead.start(*_stance_search(*request))

    def close(self) -> None:
        """Stop the searches ahead that were not asked for."""
        self._ahead.close()

    def _at(
        self, name: str, lengths: LinkLengths, foot: Point, mode: str, currents: Mapping[str, float]
    ) -> tuple[float, float]:
        state = planned_state(name, lengths, foot, mode, currents, self.motors, self.scale_sign)
        found = predict_planned(state, self.uncertainty)
        return found.value_n, found.u_n

    def _end_currents(
        self, lengths: LinkLengths, end: Point, mode: str, currents: Mapping[str, float]
    ) -> dict[str, float]:
        """The same current magnitudes in the torque signs that tension the scale at ``end``
        (what the planner would command had the pose been there)."""
        state = inverse_kinematics(lengths, end[0], end[1], mode)
        signs = max_force_per_nm(jacobian(lengths, state)).signs_x
        return {
            m: self.scale_sign * float(signs[i]) * abs(currents[m]) + 0.0
            for i, m in enumerate(MOTORS)
        }

    def ramp(
        self,
        name: str,
        lengths: LinkLengths,
        pose: PlannedPose,
        link_current_a: Mapping[str, float],
        max_fx: bool,
    ) -> RampPrediction:
        """The scale reading the model predicts once ``link_current_a`` is reached at ``pose``,
        with its uncertainty from the rig's budget; also at the stance's other end (in that
        end's own pulling signs when the ramp's are ``max_fx``)."""
        key = (name, lengths, pose.foot_m, pose.mode, tuple(sorted(link_current_a.items())), max_fx)
        if key not in self._ramps:
            value, u = self._at(name, lengths, pose.foot_m, pose.mode, link_current_a)
            other = None
            if pose.stance is not None:
                end = pose.stance.end_foot_m
                at_end = dict(link_current_a)
                if max_fx:
                    at_end = self._end_currents(lengths, end, pose.mode, link_current_a)
                end_value, end_u = self._at(name, lengths, end, pose.mode, at_end)
                other = EndPrediction(
                    foot_m=end,
                    predicted_scale_n=end_value,
                    predicted_scale_u_n=end_u,
                    current_a=at_end,
                )
            self._ramps[key] = RampPrediction(value, u, other)
        return self._ramps[key]

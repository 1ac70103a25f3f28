"""Can the logs tell the chosen parameters apart? The Jacobian of the residuals decides.

Each column is the change of every sample's prediction per unit of one parameter. Normalised to
unit length, the columns' singular values say how independent they are: a rank-deficient or
near-singular set (condition number above ``CONDITION_MAX``) means some combination of the
parameters moves no prediction the data can see, and any number the fit printed for them would
mean nothing. The parameters of that combination are named, with the run that separates them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from benchrig.calibrate.parameters import FloatArray, Parameter
from benchrig.calibrate.samples import SampleSet
from benchrig.errors import InputError

#: Largest condition number of the column-normalised Jacobian a fit is trusted with (a variance
#: inflated by up to its square, 10^6: the data then say almost nothing about a combination).
CONDITION_MAX = 1e3
#: A parameter takes part in a degenerate combination when its weight in it is at least this.
WEIGHT_MIN = 0.2
#: Currents closer than this are one level, shaft angles closer than this one pose.
LEVEL_STEP_A = 0.05
POSE_STEP_RAD = 0.01


class UnidentifiableError(InputError):
    """The logs cannot separate the parameters asked for (exit 2, nothing fitted)."""


def jacobian(
    function: Callable[[FloatArray], FloatArray], theta: FloatArray, steps: FloatArray
) -> FloatArray:
    """Central differences of ``function`` at ``theta`` with one step per parameter."""
    columns = []
    for j, step in enumerate(steps.tolist()):
        up, down = theta.copy(), theta.copy()
        up[j] += step
        down[j] -= step
        columns.append((function(up) - function(down)) / (2.0 * step))
    return np.stack(columns, axis=1) if columns else np.empty((0, 0))


@dataclass(frozen=True)
class Identifiability:
    """The condition number of the normalised Jacobian and the degenerate combinations."""

    condition: float
    degenerate: tuple[tuple[str, ...], ...]  # the parameters of each unseparable combination

    @property
    def identifiable(self) -> bool:
        """True when every combination of the parameters is seen by the data."""
        return not self.degenerate


def assess(jac: FloatArray, free: tuple[Parameter, ...]) -> Identifiability:
    """How well the columns of ``jac`` (samples x parameters) are separated."""
    norms = np.linalg.norm(jac, axis=0)
    dead = [free[j].name for j in np.flatnonzero(~(norms > 0.0))]
    if dead:
        return Identifiability(float("inf"), tuple((name,) for name in dead))
    _, s, vt = np.linalg.svd(jac / norms, full_matrices=False)
    condition = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    degenerate = []
    for value, vector in zip(s.tolist(), vt, strict=True):
        if value * CONDITION_MAX < s[0] or value == 0.0:
            weights = np.abs(vector) / np.abs(vector).max()
            degenerate.append(tuple(free[j].name for j in np.flatnonzero(weights >= WEIGHT_MIN)))
    return Identifiability(condition, tuple(degenerate))


def _levels(samples: SampleSet) -> int:
    levels: set[int] = set()
    for g in samples.groups:
        for current in (g.current_a["A"], g.current_a["D"]):
            levels.update(np.round(np.abs(current) / LEVEL_STEP_A).astype(int).tolist())
    return len(levels)


def _poses(samples: SampleSet) -> int:
    poses: set[tuple[str, int, int]] = set()
    for g in samples.groups:
        rounded = np.round(np.stack([g.position_rad["A"], g.position_rad["D"]]) / POSE_STEP_RAD)
        poses.update((g.configuration, a, d) for a, d in rounded.astype(int).T.tolist())
    return len(poses)


def advice(found: Identifiability, samples: SampleSet) -> str:
    """What cannot be told apart, what the logs hold and the run that would separate it."""
    groups = "; ".join(" and ".join(names) for names in found.degenerate)
    levels, poses = _levels(samples), _poses(samples)
    involved = {name.split(".")[0] for names in found.degenerate for name in names}
    needs = []
    if {"torque_constant_nm_per_a", "friction_nm"} <= involved or levels < 2:
        needs.append(
            "several current levels at each pose (e.g. 0.33, 0.67, 1 A: the slope "
            "is the torque constant, the offset the friction)"
        )
    if any("." in name for names in found.degenerate for name in names) or poses < 2:
        needs.append(
            "several well-conditioned poses and configurations (each motor's share of "
            "the force, and its offset, then differ from pose to pose)"
        )
    if not needs:
        needs.append("more poses and current levels")
    return (
        f"the logs cannot tell apart {groups} (condition number {found.condition:.3g} of the "
        f"normalised Jacobian, at most {CONDITION_MAX:g}); they hold {len(samples)} samples at "
        f"{levels} current level(s) and {poses} pose(s). A run with {' and '.join(needs)} "
        "separates them: protocols/calibrate.yaml is one. Or fit fewer parameters."
    )


def advice_needs() -> str:
    """The run that separates the bench's parameters, in words."""
    return (
        "a run with several current levels at several well-conditioned poses and "
        "configurations separates them: protocols/calibrate.yaml is one"
    )


def require_identifiable(found: Identifiability, samples: SampleSet, n_parameters: int) -> None:
    """Raise ``UnidentifiableError`` (exit 2) unless the data can fit the parameters."""
    if len(samples) <= n_parameters:
        raise UnidentifiableError(
            f"{len(samples)} kept sample(s) cannot fit {n_parameters} parameter(s): a fit needs "
            "more samples than parameters (protocols/calibrate.yaml takes several hundred)"
        )
    if not found.identifiable:
        raise UnidentifiableError(advice(found, samples))

"""The pose a leg holds while it morphs: joint angles at which the leg stays assembled, inside
the usable workspace and below the rig's condition ceiling in every geometry it passes through.

The axes of a morph start together and each runs at its own speed, so the geometry in between is
each link's length moved as far as its axis has got; the change is sampled in time and every
sample checked. Of the joint angles that pass, the one nearest the leg's present angles is held
(the least motion before and after).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from benchrig.model import LinkLengths, condition_number, forward_kinematics, jacobian

#: Samples of the change in time, and of each joint angle's grid (rad, over a whole turn).
MORPH_SAMPLES = 21
GRID_STEP_RAD = np.deg2rad(2.5)


def morph_geometries(
    start: LinkLengths, end: LinkLengths, speeds_m_s: Mapping[str, float]
) -> list[LinkLengths]:
    """The geometries a morph passes through, in time (each link at its axis's speed; a link
    without an axis speed jumps at the end, as an operator moving it by hand)."""
    a, b = start.as_dict(), end.as_dict()
    times = {k: abs(b[k] - a[k]) / speeds_m_s[k] for k in a if k in speeds_m_s and b[k] != a[k]}
    total = max(times.values(), default=0.0)
    out = []
    for t in np.linspace(0.0, total, MORPH_SAMPLES):
        lengths = {}
        for k in a:
            share = 1.0 if k not in times else min(t / times[k], 1.0) if times[k] > 0 else 1.0
            lengths[k] = a[k] + share * (b[k] - a[k])
        out.append(LinkLengths(**lengths))
    out.append(end)
    return out


def morph_hold_angles(
    geometries: list[LinkLengths], near: tuple[float, float] | None, kappa_max: float
) -> tuple[float, float] | None:
    """Link angles (q_A, q_D) usable and below ``kappa_max`` in every geometry, nearest ``near``
    (without: the best conditioned all through); None when no such angles exist."""
    grid = np.arange(-np.pi, np.pi, GRID_STEP_RAD)
    q_a, q_d = np.meshgrid(grid, grid, indexing="ij")
    worst = np.zeros(q_a.shape)
    for lengths in geometries:
        state = forward_kinematics(lengths, q_a, q_d, "down")
        with np.errstate(invalid="ignore"):
            kappa = condition_number(jacobian(lengths, state))
        worst = np.maximum(worst, np.where(state.usable, np.nan_to_num(kappa, nan=np.inf), np.inf))
    ok = worst <= kappa_max
    if not ok.any():
        return None
    candidates = np.stack((q_a[ok], q_d[ok]), axis=-1)
    if near is None:
        best = int(np.argmin(worst[ok]))
        return float(candidates[best, 0]), float(candidates[best, 1])
    wrapped = np.angle(np.exp(1j * (candidates - np.asarray(near))))
    best = int(np.argmin(np.sum(wrapped**2, axis=-1)))
    return float(candidates[best, 0]), float(candidates[best, 1])

"""Forward and inverse kinematics of the five-bar leg, vectorised over arrays of any shape.

Frame of the paper: A_o = (0, 0), D_o = (L_N, 0), x right, y up, angles from +x, CCW positive.
Loop: B_o = A_o + L_A u(q_A), C_o = D_o + L_D u(q_D), E_o = B_o + L_B u(q_B) = C_o + L_C u(q_C),
foot E_F = C_o + (L_C + L_E) u(q_C) (link E is rigidly in line with C).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from benchrig.errors import UnreachablePose
from benchrig.model.lengths import LinkLengths

FloatArray = NDArray[np.float64]
WorkingMode = Literal["-+", "--", "++", "+-"]
AssemblyBranch = Literal["down", "up"]
WORKING_MODES: tuple[str, ...] = ("-+", "--", "++", "+-")
ASSEMBLY_BRANCHES: tuple[str, ...] = ("down", "up")
DEFAULT_MODE: WorkingMode = "-+"

#: Slack on the law-of-cosines argument so poses exactly on the workspace boundary still close.
_COS_SLACK = 1e-12


@dataclass(frozen=True)
class LegState:
    """Every angle and joint position of the leg at one or many poses (arrays of one shape).

    Where ``reachable`` is False the other fields hold NaN.
    """

    q_a: FloatArray
    q_b: FloatArray
    q_c: FloatArray
    q_d: FloatArray
    elbow_b: FloatArray  # B_o, shape (..., 2)
    elbow_c: FloatArray  # C_o, shape (..., 2)
    knee_e: FloatArray  # E_o, shape (..., 2)
    foot: FloatArray  # E_F, shape (..., 2)
    reachable: NDArray[np.bool_]

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the batch of poses."""
        return tuple(self.q_a.shape)

    @property
    def usable(self) -> NDArray[np.bool_]:
        """Reachable and both elbows strictly above the foot (the paper's usable workspace)."""
        with np.errstate(invalid="ignore"):
            above = (self.elbow_b[..., 1] > self.foot[..., 1]) & (
                self.elbow_c[..., 1] > self.foot[..., 1]
            )
        return self.reachable & above


def _unit(angle: FloatArray) -> FloatArray:
    return np.stack((np.cos(angle), np.sin(angle)), axis=-1)


def _column(length: float | FloatArray) -> FloatArray:
    """A length as a column against (..., 2) positions (arrays of lengths broadcast per pose)."""
    return np.asarray(length, dtype=np.float64)[..., None]


def _along(length: float | FloatArray, angle: FloatArray) -> FloatArray:
    """length * u(angle), shape (..., 2); ``length`` may be an array broadcasting with
    ``angle`` (a batch of perturbed geometries, ``benchrig.model.uncertainty``)."""
    return _column(length) * _unit(angle)


def _mode_signs(mode: str) -> tuple[float, float]:
    if mode not in WORKING_MODES:
        raise UnreachablePose(
            f"unknown working mode {mode!r}; modes are {', '.join(WORKING_MODES)}"
        )
    return (-1.0 if mode[0] == "-" else 1.0), (-1.0 if mode[1] == "-" else 1.0)


def _cosine_angle(
    near: FloatArray, far: float, dist: FloatArray
) -> tuple[FloatArray, NDArray[np.bool_], FloatArray]:
    """Angle at the vertex between sides ``near`` and ``dist`` opposite ``far`` (law of cosines).

    Returns the angle (NaN where the triangle cannot close), the closing mask and the excess
    distance by which it fails to close (0 where it closes).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        cos_arg = (near**2 + dist**2 - far**2) / (2.0 * near * dist)
    closes = np.abs(cos_arg) <= 1.0 + _COS_SLACK
    angle = np.where(closes, np.arccos(np.clip(cos_arg, -1.0, 1.0)), np.nan)
    too_far = dist - (near + far)
    too_near = np.abs(near - far) - dist
    excess = np.where(closes, 0.0, np.maximum(too_far, too_near))
    return angle, closes, excess


def inverse_kinematics(
    lengths: LinkLengths, x: ArrayLike, y: ArrayLike, mode: str = DEFAULT_MODE
) -> LegState:
    """Joint angles that put the foot at (x, y) in the working mode ``mode``.

    ``mode`` names the branches of q_A and q_D (``"-+"``: q_A takes the − branch of its arccos,
    q_D the +, the paper's default). Array inputs give arrays with a reachability mask; a scalar
    input that cannot be reached raises ``UnreachablePose`` saying which loop fails and by how much.
    """
    sign_a, sign_d = _mode_signs(mode)
    xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    arm = lengths.foot_arm_m
    # D side: C_o is L_D from D_o and (L_C + L_E) from the foot.
    dx, dy = xb - lengths.N, yb
    r_d = np.hypot(dx, dy)
    gamma_d, closes_d, excess_d = _cosine_angle(np.full_like(r_d, lengths.D), arm, r_d)
    q_d = np.arctan2(dy, dx) + sign_d * gamma_d
    c_o = np.stack((lengths.N + lengths.D * np.cos(q_d), lengths.D * np.sin(q_d)), axis=-1)
    foot = np.stack((xb, yb), axis=-1)
    # E_o lies on C_o -> foot, L_C from C_o.
    e_o = (_column(lengths.C) * foot + _column(lengths.E) * c_o) / _column(arm)
    r_a = np.hypot(e_o[..., 0], e_o[..., 1])
    gamma_a, closes_a, excess_a = _cosine_angle(np.full_like(r_a, lengths.A), lengths.B, r_a)
    q_a = np.arctan2(e_o[..., 1], e_o[..., 0]) + sign_a * gamma_a
    reachable = closes_d & np.where(closes_d, closes_a, False)
    if reachable.ndim == 0 and not bool(reachable):
        _raise_unreachable(
            lengths,
            float(xb),
            float(yb),
            bool(closes_d),
            float(excess_d),
            float(excess_a),
            float(r_d),
            float(r_a),
        )
    b_o = _along(lengths.A, q_a)
    q_b = np.arctan2(e_o[..., 1] - b_o[..., 1], e_o[..., 0] - b_o[..., 0])
    q_c = np.arctan2(yb - c_o[..., 1], xb - c_o[..., 0])
    return _masked_state(q_a, q_b, q_c, q_d, b_o, c_o, e_o, foot, reachable)


def _raise_unreachable(
    lengths: LinkLengths,
    x: float,
    y: float,
    closes_d: bool,
    excess_d: float,
    excess_a: float,
    r_d: float,
    r_a: float,
) -> None:
    where = f"foot ({x:.4f}, {y:.4f}) m"
    if not closes_d:
        reach = (abs(lengths.D - lengths.foot_arm_m), lengths.D + lengths.foot_arm_m)
        raise UnreachablePose(
            f"{where} unreachable: loop D-C-E cannot close, the foot is {r_d:.4f} m from D_o, "
            f"outside [{reach[0]:.4f}, {reach[1]:.4f}] m by {excess_d:.4f} m"
        )
    reach = (abs(lengths.A - lengths.B), lengths.A + lengths.B)
    raise UnreachablePose(
        f"{where} unreachable: loop A-B cannot close, E_o is {r_a:.4f} m from A_o, "
        f"outside [{reach[0]:.4f}, {reach[1]:.4f}] m by {excess_a:.4f} m"
    )


def _masked_state(
    q_a: FloatArray,
    q_b: FloatArray,
    q_c: FloatArray,
    q_d: FloatArray,
    b_o: FloatArray,
    c_o: FloatArray,
    e_o: FloatArray,
    foot: FloatArray,
    reachable: NDArray[np.bool_],
) -> LegState:
    reachable = np.asarray(reachable, dtype=bool)
    if reachable.all():
        return LegState(q_a, q_b, q_c, q_d, b_o, c_o, e_o, foot, reachable)
    nan = np.nan
    mask2 = reachable[..., None]
    return LegState(
        q_a=np.where(reachable, q_a, nan),
        q_b=np.where(reachable, q_b, nan),
        q_c=np.where(reachable, q_c, nan),
        q_d=np.where(reachable, q_d, nan),
        elbow_b=np.where(mask2, b_o, nan),
        elbow_c=np.where(mask2, c_o, nan),
        knee_e=np.where(mask2, e_o, nan),
        foot=np.where(mask2, foot, nan),
        reachable=np.asarray(reachable, dtype=bool),
    )


def forward_kinematics(
    lengths: LinkLengths, q_a: ArrayLike, q_d: ArrayLike, branch: str = "down"
) -> LegState:
    """Foot position and passive angles from the driven angles (q_A, q_D).

    ``branch`` picks one of the two assemblies: ``"down"`` puts E_o to the right of the line
    B_o -> C_o (below the elbows when B_o is left of C_o, the leg of the paper), ``"up"`` mirrors
    it. A scalar input that cannot assemble raises ``UnreachablePose``.
    """
    if branch not in ASSEMBLY_BRANCHES:
        raise UnreachablePose(f"unknown assembly branch {branch!r}; branches are down, up")
    qa, qd = np.broadcast_arrays(
        np.asarray(q_a, dtype=np.float64), np.asarray(q_d, dtype=np.float64)
    )
    b_o = _along(lengths.A, qa)
    c_o = np.stack((lengths.N + lengths.D * np.cos(qd), lengths.D * np.sin(qd)), axis=-1)
    bc = c_o - b_o
    dist = np.hypot(bc[..., 0], bc[..., 1])
    # Angle at B_o between B_o->C_o and B_o->E_o.
    gamma_b, closes, excess = _cosine_angle(np.full_like(dist, lengths.B), lengths.C, dist)
    if closes.ndim == 0 and not bool(closes):
        raise UnreachablePose(
            f"joints (q_A {float(qa):.4f}, q_D {float(qd):.4f}) rad cannot assemble: elbows "
            f"{float(dist):.4f} m apart, outside [{abs(lengths.B - lengths.C):.4f}, "
            f"{lengths.B + lengths.C:.4f}] m by {float(excess):.4f} m"
        )
    side = -1.0 if branch == "down" else 1.0
    q_b = np.arctan2(bc[..., 1], bc[..., 0]) + side * gamma_b
    e_o = b_o + _along(lengths.B, q_b)
    q_c = np.arctan2(e_o[..., 1] - c_o[..., 1], e_o[..., 0] - c_o[..., 0])
    foot = c_o + _along(lengths.foot_arm_m, q_c)
    return _masked_state(qa, q_b, q_c, qd, b_o, c_o, e_o, foot, closes)


def assembly_branch(state: LegState) -> NDArray[np.str_]:
    """Which forward-kinematics branch (``down`` or ``up``) a state is in, per pose."""
    bc = state.elbow_c - state.elbow_b
    be = state.knee_e - state.elbow_b
    cross = bc[..., 0] * be[..., 1] - bc[..., 1] * be[..., 0]
    return np.where(cross <= 0.0, "down", "up")


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Angle wrapped to (-pi, pi]."""
    a = np.asarray(angle, dtype=np.float64)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def working_mode(lengths: LinkLengths, state: LegState) -> NDArray[np.str_]:
    """The working mode (``-+`` etc.) of each pose: the branch signs IK needs to reproduce it."""
    foot_dir = np.arctan2(state.foot[..., 1], state.foot[..., 0] - lengths.N)
    knee_dir = np.arctan2(state.knee_e[..., 1], state.knee_e[..., 0])
    sign_d = np.where(wrap_angle(state.q_d - foot_dir) >= 0.0, "+", "-")
    sign_a = np.where(wrap_angle(state.q_a - knee_dir) >= 0.0, "+", "-")
    return np.char.add(sign_a, sign_d)

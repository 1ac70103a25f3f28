"""The leg and its workspace as drawable arrays: link strips, joints, foot, outline, heat map.

Pure NumPy over many poses at once (``benchrig.model`` does the kinematics); the translation
layer and the model view turn these arrays into Rerun columns.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import contourpy
import numpy as np
import rerun as rr
from numpy.typing import NDArray

from benchrig.model import LegState, LinkLengths, WorkspaceGrid, forward_kinematics, workspace
from benchrig.viz import style
from benchrig.viz.style import colour_range, heat_colours

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LegDrawing:
    """``n`` poses of the leg: six link strips (``LINK_ORDER``), five joints, the foot.

    ``ok`` marks the poses that assemble; the arrays hold NaN elsewhere.
    """

    strips: FloatArray  # (n, 6, 2, 2): N, A, D, B, C, E, each from-point and to-point
    joints: FloatArray  # (n, 5, 2): A_o, D_o, B_o, C_o, E_o
    foot: FloatArray  # (n, 2)
    ok: NDArray[np.bool_]  # (n,)

    def __len__(self) -> int:
        return len(self.foot)

    def select(self, mask: NDArray[np.bool_]) -> LegDrawing:
        """The poses where ``mask`` is True."""
        return LegDrawing(self.strips[mask], self.joints[mask], self.foot[mask], self.ok[mask])


def drawing_from_state(lengths: LinkLengths, state: LegState) -> LegDrawing:
    """The drawable arrays of a (1-D batch of) ``LegState`` in geometry ``lengths``."""
    b_o = np.atleast_2d(state.elbow_b)
    c_o = np.atleast_2d(state.elbow_c)
    e_o = np.atleast_2d(state.knee_e)
    foot = np.atleast_2d(state.foot)
    n = len(foot)
    a_o = np.zeros((n, 2))
    d_o = np.zeros((n, 2))
    d_o[:, 0] = lengths.N
    strips = np.stack(
        [
            np.stack(pair, axis=1)
            for pair in ((a_o, d_o), (a_o, b_o), (d_o, c_o), (b_o, e_o), (c_o, e_o), (e_o, foot))
        ],
        axis=1,
    )
    joints = np.stack((a_o, d_o, b_o, c_o, e_o), axis=1)
    ok = np.atleast_1d(np.asarray(state.reachable, dtype=bool)) & np.isfinite(foot).all(axis=1)
    return LegDrawing(strips, joints, foot, ok)


def draw_leg(
    lengths: LinkLengths, q_a: FloatArray, q_d: FloatArray, branch: str = "down"
) -> LegDrawing:
    """The leg at driven angles ``q_a``, ``q_d`` (1-D arrays, rad) by forward kinematics."""
    q_a = np.atleast_1d(np.asarray(q_a, dtype=np.float64))
    q_d = np.atleast_1d(np.asarray(q_d, dtype=np.float64))
    with np.errstate(invalid="ignore"):
        state = forward_kinematics(lengths, q_a, q_d, branch)
    return drawing_from_state(lengths, state)


@dataclass(frozen=True)
class WorkspaceLayer:
    """The usable workspace of one geometry as an outline and a max-|F_x| heat map.

    The image's row 0 is the grid's lowest y; the pixel (column c, row r) covers the grid cell
    centred on (xs[c], ys[r]): place it with ``translation_m`` and ``pixel_m`` as its transform.
    """

    outline: tuple[FloatArray, ...]  # closed polylines (k, 2), m
    image: NDArray[np.uint8]  # (rows, columns, 4) RGBA, transparent outside the workspace
    translation_m: tuple[float, float]
    pixel_m: float
    area_m2: float
    fx_range_per_nm: tuple[float, float]  # colour scale, N per N·m


@functools.lru_cache(maxsize=32)
def workspace_grid(lengths: LinkLengths, resolution_m: float) -> WorkspaceGrid:
    """``benchrig.model.workspace`` with its maps, cached per geometry (do not modify it)."""
    return workspace(lengths, resolution_m)


@functools.lru_cache(maxsize=32)
def workspace_layer(lengths: LinkLengths, resolution_m: float) -> WorkspaceLayer:
    """Outline and heat map of the usable workspace of ``lengths`` (cached per geometry)."""
    grid = workspace_grid(lengths, resolution_m)
    outline: tuple[FloatArray, ...] = ()
    if grid.usable.any() and len(grid.xs) > 1 and len(grid.ys) > 1:
        generator = contourpy.contour_generator(
            x=grid.xs, y=grid.ys, z=grid.usable.astype(np.float64), line_type="Separate"
        )
        outline = tuple(np.asarray(line, dtype=np.float64) for line in generator.lines(0.5))
    low, high = colour_range(grid.max_fx_per_nm)
    image = heat_colours(grid.max_fx_per_nm, low, high)
    half = 0.5 * grid.resolution_m
    return WorkspaceLayer(
        outline=outline,
        image=image,
        translation_m=(float(grid.xs[0]) - half, float(grid.ys[0]) - half),
        pixel_m=grid.resolution_m,
        area_m2=grid.area_m2,
        fx_range_per_nm=(low, high),
    )


def link_strips_style() -> rr.LineStrips2D:
    """The static look of the six links (paper colours, labels, width), for the run view and
    the model view alike; the strips themselves are sent per pose."""
    return rr.LineStrips2D.from_fields(
        colors=[style.LINK_RGB[name] for name in style.LINK_ORDER],
        labels=list(style.LINK_ORDER),
        show_labels=False,
        radii=rr.components.Radius.ui_points(style.LINK_WIDTH_UI / 2),
        draw_order=style.DRAW_LINKS,
    )

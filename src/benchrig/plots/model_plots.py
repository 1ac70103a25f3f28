"""Figures of the five-bar model: workspace outline, force and condition maps, the linkage."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from benchrig.files import replacing
from benchrig.model import LegState, LinkLengths, WorkspaceGrid

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: The paper's colours: A red, D blue, B yellow, C green, N grey, E purple.
LINK_COLOURS: dict[str, str] = {
    "A": "#d62728",
    "D": "#1f77b4",
    "B": "#e6c619",
    "C": "#2ca02c",
    "N": "#7f7f7f",
    "E": "#9467bd",
}


def _figure(ncols: int, width_in: float) -> tuple[Figure, list[Axes]]:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, 4.2), layout="constrained")
    axes = [fig.add_subplot(1, ncols, i + 1) for i in range(ncols)]
    return fig, axes


def _save(fig: Figure, path: Path) -> None:
    """Write atomically: a temp file in the same folder, then ``os.replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


class LinkageArtists:
    """The lines of a drawn leg, kept so that the same axes can show another pose later."""

    def __init__(self, ax: Axes, label: str | None = None) -> None:
        self.links = {
            name: ax.plot([], [], color=LINK_COLOURS[name], lw=3, solid_capstyle="round")[0]
            for name in "NADBCE"  # the ground link first, the foot link on top
        }
        self.joints = ax.plot([], [], "o", color="black", ms=4)[0]
        self.foot = ax.plot([], [], "*", color="black", ms=10, label=label)[0]

    def show(self, lengths: LinkLengths, state: LegState | None) -> None:
        """The leg at one pose (scalar ``state``); None hides it."""
        for line in (*self.links.values(), self.joints, self.foot):
            line.set_visible(state is not None)
        if state is None:
            return
        a_o = np.array([0.0, 0.0])
        d_o = np.array([lengths.N, 0.0])
        b_o, c_o = np.asarray(state.elbow_b), np.asarray(state.elbow_c)
        e_o, foot = np.asarray(state.knee_e), np.asarray(state.foot)
        segments = {
            "N": (a_o, d_o),
            "A": (a_o, b_o),
            "D": (d_o, c_o),
            "B": (b_o, e_o),
            "C": (c_o, e_o),
            "E": (e_o, foot),
        }
        for name, (p, q) in segments.items():
            self.links[name].set_data([p[0], q[0]], [p[1], q[1]])
        joints = np.array([a_o, d_o, b_o, c_o, e_o])
        self.joints.set_data(joints[:, 0], joints[:, 1])
        self.foot.set_data([foot[0]], [foot[1]])


def draw_linkage(ax: Axes, lengths: LinkLengths, state: LegState, label: str | None = None) -> None:
    """Draw the leg at one pose in the paper's colours (scalar ``state``)."""
    LinkageArtists(ax, label).show(lengths, state)


#: Colours span these percentiles of a map (the singular edges would swamp the scale).
COLOUR_PERCENTILES = (1.0, 97.0)


def map_limits(values: np.ndarray) -> tuple[float, float]:
    """Colour range of a map: 1st to 97th percentile (the singular edges would swamp it)."""
    finite = values[np.isfinite(values)]
    if not finite.size:
        return 0.0, 1.0
    low, high = np.percentile(finite, COLOUR_PERCENTILES)
    return float(low), float(high)


@dataclass(frozen=True)
class ColourScale:
    """The value range a map's colours span; ``capped`` when some values lie above it."""

    vmin: float
    vmax: float
    capped: bool


def draw_map(
    ax: Axes, grid: WorkspaceGrid, values: np.ndarray, cmap: str, unit: str
) -> ColourScale:
    """A map over the grid with a colour bar (1st-97th percentile: the singular edges would
    swamp the scale; a capped bar says so and ends in an arrow) and the usable-workspace
    outline in black."""
    vmin, vmax = map_limits(values)
    finite = values[np.isfinite(values)]
    capped = bool(finite.size and float(finite.max()) > vmax)
    image = ax.imshow(
        values,
        origin="lower",
        extent=grid.extent_m,
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        interpolation="nearest",
    )
    label = unit
    if capped:
        label += (
            f"\ncolours capped at {float(vmax):.3g} ({COLOUR_PERCENTILES[1]:g}th percentile; "
            f"max {float(finite.max()):.3g})"
        )
    bar = ax.figure.colorbar(image, ax=ax, shrink=0.85, extend="max" if capped else "neither")
    bar.set_label(label)
    if grid.usable.any():
        ax.contour(
            grid.xs,
            grid.ys,
            grid.usable.astype(float),
            levels=[0.5],
            colors="black",
            linewidths=0.8,
        )
    return ColourScale(float(vmin), float(vmax), capped)


def _masked_map(
    ax: Axes, grid: WorkspaceGrid, values: np.ndarray, title: str, unit: str, cmap: str
) -> ColourScale:
    scale = draw_map(ax, grid, values, cmap, unit)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    return scale


def save_workspace_plot(grid: WorkspaceGrid, name: str, path: Path) -> None:
    """One preset: the usable workspace outline over its max-|F_x| map (N per N·m)."""
    fig, (ax,) = _figure(1, 6.0)
    _masked_map(
        ax,
        grid,
        grid.max_fx_per_nm,
        f"{name}: usable workspace {grid.area_m2:.4f} m², max |F_x|",
        "max |F_x| per N·m of torque (N/(N·m))",
        "viridis",
    )
    _save(fig, path)


def save_force_maps(
    grid: WorkspaceGrid, name: str, pose: LegState | None, path: Path
) -> dict[str, ColourScale]:
    """Max |F_x|, max |F_y| and condition-number maps side by side, the leg drawn at ``pose``;
    returns each map's colour scale (``max_fx_per_nm``, ``max_fy_per_nm``,
    ``condition_number``)."""
    fig, axes = _figure(3, 16.0)
    panels = (
        ("max_fx_per_nm", grid.max_fx_per_nm, "max |F_x| per N·m", "N/(N·m)", "viridis"),
        ("max_fy_per_nm", grid.max_fy_per_nm, "max |F_y| per N·m", "N/(N·m)", "viridis"),
        ("condition_number", grid.condition, "condition number κ(J)", "κ (1)", "magma_r"),
    )
    scales: dict[str, ColourScale] = {}
    for ax, (key, values, title, unit, cmap) in zip(axes, panels, strict=True):
        scales[key] = _masked_map(ax, grid, values, f"{name}: {title}", unit, cmap)
        if pose is not None:
            draw_linkage(ax, grid.lengths, pose)
    _save(fig, path)
    return scales

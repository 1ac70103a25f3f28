"""Figures of a walk for the report: the foot path planned against reported, the foot's velocity
through the stances, each motor's power tau q_dot, and the scale's drag force (SVG bytes).

Inputs are plain arrays (seconds from the walk's start, metres, newtons, watts); stances are
(start, end) pairs in the same seconds, shaded in every time plot. Drawn in the report's style.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from benchrig.plots.canvas import plot_text, render
from benchrig.plots.canvas import report_style as _style
from benchrig.plots.ramps import MEASURED_COLOUR, MOTOR_COLOURS, PREDICTED_COLOUR

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

STANCE_SHADE = "#1a7f37"
LIMIT_COLOUR = "#cf222e"


@dataclass(frozen=True)
class WalkPlot:
    """One walk, ready to draw."""

    title: str
    t_s: np.ndarray
    foot_m: np.ndarray  # (n, 2)
    planned_m: np.ndarray  # (n, 2)
    velocity_m_s: np.ndarray  # (n, 2)
    planned_vx_m_s: float
    power_w: Mapping[str, np.ndarray]
    stances_s: Sequence[tuple[float, float]]
    scale_t_s: np.ndarray
    scale_n: np.ndarray


def _figure(width_in: float, height_in: float) -> Figure:
    """A figure laid out by matplotlib (a walk has a few figures, not one per repeat)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), layout="constrained")


def svg_bytes(fig: Figure) -> bytes:
    """The figure as SVG without a date stamp (inside the report style)."""
    return render(fig, "svg")


def _shade(ax: Axes, stances: Sequence[tuple[float, float]]) -> None:
    for k, (a, b) in enumerate(stances):
        ax.axvspan(a, b, color=STANCE_SHADE, alpha=0.08, label="stance" if k == 0 else None)


def _over_time(ax: Axes, walk: WalkPlot, ylabel: str, title: str) -> None:
    """The stances shaded, the axes labelled, the legend: every time plot of a walk."""
    _shade(ax, walk.stances_s)
    ax.set_xlabel("time from the walk's start (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(plot_text(f"{walk.title}: {title}"))
    ax.legend(loc="upper right")


def foot_path_svg(walk: WalkPlot) -> bytes:
    """The foot in the leg's frame: planned path (dashed) and the reported one (FK)."""
    with _style():
        fig = _figure(6.5, 4.0)
        ax = fig.add_subplot(1, 1, 1)
        ax.plot(*(walk.planned_m * 1000).T, "--", color=PREDICTED_COLOUR, lw=1.2, label="planned")
        ax.plot(*(walk.foot_m * 1000).T, color=MEASURED_COLOUR, lw=0.8, label="reported (FK)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(plot_text(walk.title))
        ax.legend(loc="best")
        return svg_bytes(fig)


def stance_velocity_svg(walk: WalkPlot) -> bytes:
    """x_dot against the planned stance speed, and y_dot, through the walk (stances shaded)."""
    with _style():
        fig = _figure(8.0, 4.6)
        ax_x, ax_y = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
        v = walk.velocity_m_s * 1000
        ax_x.plot(walk.t_s, v[:, 0], color=MEASURED_COLOUR, lw=0.7, label="x_dot")
        ax_x.axhline(walk.planned_vx_m_s * 1000, color=PREDICTED_COLOUR, ls="--", label="planned")
        ax_y.plot(walk.t_s, v[:, 1], color=MEASURED_COLOUR, lw=0.7, label="y_dot")
        ax_y.axhline(0.0, color=PREDICTED_COLOUR, ls="--", label="flat stance")
        for ax, name in ((ax_x, "x_dot (mm/s)"), (ax_y, "y_dot (mm/s)")):
            _shade(ax, walk.stances_s)
            ax.set_ylabel(name)
            ax.legend(loc="upper right")
        ax_y.set_xlabel("time from the walk's start (s)")
        ax_x.set_title(plot_text(f"{walk.title}: foot velocity (J q_dot of the reported states)"))
        return svg_bytes(fig)


def motor_power_svg(walk: WalkPlot) -> bytes:
    """tau q_dot of each motor through the walk: positive where the motor drives its joint."""
    with _style():
        fig = _figure(8.0, 3.4)
        ax = fig.add_subplot(1, 1, 1)
        for motor, power in walk.power_w.items():
            colour = MOTOR_COLOURS.get(motor, None)
            ax.plot(walk.t_s, power, lw=0.7, color=colour, label=plot_text(f"tau q_dot {motor}"))
        ax.axhline(0.0, color="#57606a", lw=0.6)
        _over_time(ax, walk, "power (W)", "work alignment")
        return svg_bytes(fig)


def drag_svg(walk: WalkPlot, limit_n: float | None) -> bytes:
    """The crane scale's reading through the walk, with the drag force asked for."""
    with _style():
        fig = _figure(8.0, 3.0)
        ax = fig.add_subplot(1, 1, 1)
        ax.plot(
            walk.scale_t_s, walk.scale_n, ".-", color=MEASURED_COLOUR, lw=0.7, ms=3, label="scale"
        )
        if limit_n is not None and np.isfinite(limit_n):
            ax.axhline(limit_n, color=LIMIT_COLOUR, ls="--", label="drag force asked")
        _over_time(ax, walk, "scale (N)", "drag force at the crane scale")
        return svg_bytes(fig)

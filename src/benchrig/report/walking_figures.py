"""The report's figures of a configuration's walks: foot path, velocity through the stances,
motor power, drag force (``benchrig.plots.walking_plots``), as ``Figure`` values."""

from __future__ import annotations

import math

import numpy as np

from benchrig.plots.walking_plots import (
    WalkPlot,
    drag_svg,
    foot_path_svg,
    motor_power_svg,
    stance_velocity_svg,
)
from benchrig.report.figures import Figure
from benchrig.report.results import ConfigurationResult
from benchrig.report.walk_gather import WalkSeries

#: Longest series drawn per walk (thinned by a fixed stride beyond).
WALK_POINTS_MAX = 800


def _plot(config: str, walk: WalkSeries, number: int) -> WalkPlot:
    stride = max(1, math.ceil(len(walk.time_ns) / WALK_POINTS_MAX))
    rows = slice(None, None, stride)
    t_s = (walk.time_ns[rows] - walk.t0_ns) / 1e9
    return WalkPlot(
        title=f"{config}, walk {number}",
        t_s=t_s,
        foot_m=walk.foot_m[rows],
        planned_m=walk.planned_m[rows],
        velocity_m_s=walk.foot_velocity_m_s[rows],
        planned_vx_m_s=walk.stance_velocity_m_s[0],
        power_w={m: p[rows] for m, p in walk.power_w.items()},
        stances_s=[
            ((s.start_ns - walk.t0_ns) / 1e9, (s.end_ns - walk.t0_ns) / 1e9) for s in walk.stances
        ],
        scale_t_s=(walk.scale_time_ns - walk.t0_ns) / 1e9,
        scale_n=walk.scale_n,
    )


def walking_figures(config: ConfigurationResult) -> list[Figure]:
    """Every walk's figures (none for a configuration that did not walk)."""
    limit = next((c.limit for c in config.checks if c.name == "drag_force"), None)
    figures = []
    for number, walk in enumerate(config.walks, start=1):
        plot = _plot(config.name, walk, number)
        figures += [
            Figure(
                f"Foot path of {plot.title}",
                "The planned foot path (dashed) and the foot where the reported joint angles put "
                "it (forward kinematics through the rig calibration).",
                foot_path_svg(plot),
            ),
            Figure(
                f"Foot velocity of {plot.title}",
                "x_dot against the planned stance speed and y_dot against a flat stance, the "
                "stances shaded.",
                stance_velocity_svg(plot),
            ),
            Figure(
                f"Motor power of {plot.title}",
                "tau q_dot of each motor (link frame, from the reported currents and "
                "velocities), the stances shaded.",
                motor_power_svg(plot),
            ),
        ]
        if walk.on_ground and len(walk.scale_n):
            figures.append(
                Figure(
                    f"Drag force of {plot.title}",
                    "The crane scale's reading through the walk and the drag force asked for.",
                    drag_svg(plot, None if limit is None else float(np.float64(limit))),
                )
            )
    return figures

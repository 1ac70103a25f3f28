"""The report's figures from its results: comparison bars, ramps, force maps, trends.

One ``FigureMaker`` renders every figure of one report. It computes each geometry's workspace
grid once and draws every configuration's ramps, and every force map, on one reused figure
each (building a figure costs as much as drawing it); what a figure shows is set in full on
every draw, so a figure's bytes depend on its data alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from benchrig.errors import UnreachablePose
from benchrig.model import LinkLengths, WorkspaceGrid, forward_kinematics, workspace
from benchrig.plots.canvas import MEDIA_TYPES, ImageFormat
from benchrig.plots.ramps import RampCanvas, RampRepeat
from benchrig.plots.report_plots import (
    ComparisonBar,
    ForceMapCanvas,
    TrendSeries,
    comparison_image,
    trend_image,
)
from benchrig.report.results import ConfigurationResult, RunReport, Trend
from benchrig.report.text import repeat_text

#: Grid of the force maps: coarse enough to be quick, fine enough to read.
FORCE_MAP_RESOLUTION_M = 0.002
#: The format the figures are drawn in (SVG: vector, searchable, as fast as PNG here).
IMAGE_FORMAT: ImageFormat = "svg"


@dataclass(frozen=True)
class Figure:
    """One rendered figure: what it shows (alt text), its image bytes and their media type."""

    title: str
    alt: str
    svg: bytes
    media_type: str = MEDIA_TYPES["svg"]


class FigureMaker:
    """Renders the figures of one report (grids computed once, figure objects reused)."""

    def __init__(self, image_format: ImageFormat = IMAGE_FORMAT) -> None:
        self.image_format = image_format
        self._grids: dict[LinkLengths, WorkspaceGrid] = {}
        self._ramps: RampCanvas | None = None
        self._maps: ForceMapCanvas | None = None

    def _figure(self, title: str, alt: str, data: bytes) -> Figure:
        return Figure(title, alt, data, MEDIA_TYPES[self.image_format])

    def _grid(self, lengths: LinkLengths) -> WorkspaceGrid:
        if lengths not in self._grids:
            self._grids[lengths] = workspace(lengths, FORCE_MAP_RESOLUTION_M)
        return self._grids[lengths]

    def comparison(self, run: RunReport) -> Figure:
        """Measured vs predicted bars for every configuration of a run."""
        bars = [
            ComparisonBar(
                name=c.name,
                verdict=c.verdict.value,
                measured_n=c.measured.mean,
                ci_low_n=c.measured.ci_low,
                ci_high_n=c.measured.ci_high,
                predicted_n=c.predicted.mean,
                tolerance_n=c.limit_n,
                model_only_n=c.model_only_n,
            )
            for c in run.configurations
        ]
        return self._figure(
            "Measured against predicted",
            "Bars per configuration: measured F_x with its 95 % interval, the prediction from "
            "the reported motor states with its tolerance, and the model-only prediction.",
            comparison_image(bars, self.image_format),
        )

    def ramps(self, run: RunReport, config: ConfigurationResult) -> Figure | None:
        """Every repeat's current ramp and scale force on one time line, windows marked."""
        traces = [t for t in run.traces if t.configuration == config.name]
        if not traces:
            return None
        start_ns = min(t.t0_ns for t in traces)
        repeats = [
            RampRepeat(
                label=f"repeat {repeat_text(t.repeat)}",
                offset_s=(t.t0_ns - start_ns) / 1e9,
                motor_t_s=t.motor_t_s,
                current_a=t.current_a,
                command_t_s=t.command_t_s,
                command_current_a=t.command_current_a,
                scale_t_s=t.scale_t_s,
                scale_n=t.scale_n,
                kept_t_s=t.kept_t_s,
                kept_n=t.kept_n,
                windows_s=t.windows_s,
                predicted_n=t.predicted_scale_n,
            )
            for t in traces
        ]
        if self._ramps is None:
            self._ramps = RampCanvas()
        return self._figure(
            f"Repeats of {config.name}",
            f"Motor currents and scale force over time for the repeats of {config.name} side "
            "by side, the sampled windows shaded and the samples kept marked.",
            self._ramps.draw(f"{config.name}: repeats", repeats, self.image_format),
        )

    def force_map(self, config: ConfigurationResult) -> Figure | None:
        """The max-|F_x| map of the configuration with its planned and reported pose."""
        pose = config.pose
        if pose is None or not {"A", "D"} <= set(pose.q_rad):
            return None
        try:
            planned = forward_kinematics(
                config.lengths, pose.q_rad["A"], pose.q_rad["D"], pose.branch
            )
        except UnreachablePose:
            planned = None
        kappa = pose.condition_number
        kappa_text = f", κ {kappa:.1f}" if kappa is not None and math.isfinite(kappa) else ""
        title = f"{config.name}: foot ({pose.foot_m[0]:.3f}, {pose.foot_m[1]:.3f}) m{kappa_text}"
        if self._maps is None:
            self._maps = ForceMapCanvas()
        return self._figure(
            f"Force map of {config.name}",
            f"Largest |F_x| per N·m over the usable workspace of {config.name}, with the leg at "
            "its planned pose.",
            self._maps.draw(
                self._grid(config.lengths),
                title,
                planned,
                _measured_foot(config),
                self.image_format,
            ),
        )

    def trend(self, trend: Trend) -> Figure:
        """Measured and predicted force per configuration across the runs of one protocol."""
        labels = list(trend.run_labels)
        series = []
        for name, points in trend.series:
            by_run = {p.run_label: p for p in points}
            series.append(
                TrendSeries(
                    name,
                    [_value(by_run, r, "measured_n") for r in labels],
                    [_value(by_run, r, "half_width_n") for r in labels],
                    [_value(by_run, r, "predicted_n") for r in labels],
                )
            )
        return self._figure(
            f"Trend of {trend.protocol}",
            f"Measured and predicted F_x per configuration across {len(labels)} runs of "
            f"{trend.protocol}.",
            trend_image(labels, series, self.image_format),
        )


def _measured_foot(config: ConfigurationResult) -> tuple[float, float] | None:
    """Where the mean reported joint angles put the foot, if they assemble."""
    pose = config.pose
    angles = [r.q_rad for r in config.repeats if r.q_rad is not None]
    if pose is None or not angles:
        return None
    q_a = float(np.mean([q["A"] for q in angles]))
    q_d = float(np.mean([q["D"] for q in angles]))
    try:
        foot = forward_kinematics(config.lengths, q_a, q_d, pose.branch).foot
    except UnreachablePose:
        return None
    return float(foot[0]), float(foot[1])


def _value(points: Mapping[str, object], run: str, attr: str) -> float:
    point = points.get(run)
    value = getattr(point, attr) if point is not None else None
    return float(value) if value is not None else math.nan

"""The report's figures from its results: comparison bars, ramps, force maps, trends.

One ``FigureMaker`` renders every figure of one report. Each figure is first a job of plain
data (``benchrig.plots.jobs``); the maker draws it on figure objects reused for the whole
report (building a figure costs as much as drawing it), or, given a ``DrawPool``, hands every
job of the report to the pool's workers at once (``prefetch``) and takes their bytes. What a
figure shows is set in full on every draw, so a figure's bytes depend on its data alone.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Mapping
from dataclasses import dataclass

import numpy as np

from benchrig.errors import UnreachablePose
from benchrig.model import forward_kinematics
from benchrig.plots.canvas import MEDIA_TYPES, ImageFormat
from benchrig.plots.jobs import (
    Canvases,
    ComparisonJob,
    DrawPool,
    FigureJob,
    ForceMapJob,
    RampsJob,
    TrendJob,
)
from benchrig.plots.ramps import RampRepeat
from benchrig.plots.report_plots import ComparisonBar, TrendSeries
from benchrig.report.results import ConfigurationResult, Report, RunReport, Trend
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


@dataclass(frozen=True)
class _Planned:
    """A figure before it is drawn: its caption, alt text and job."""

    title: str
    alt: str
    job: FigureJob


def shows_comparison(run: RunReport) -> bool:
    """The run has a pull test to compare (walks alone have no measured-against-predicted)."""
    return any(check.name == "force" for c in run.configurations for check in c.checks)


class FigureMaker:
    """Renders the figures of one report (grids computed once, figure objects reused)."""

    def __init__(self, image_format: ImageFormat = IMAGE_FORMAT) -> None:
        self.image_format = image_format
        self._canvases = Canvases()
        self._drawn: dict[Hashable, bytes] = {}
        self._pool: DrawPool | None = None

    def prefetch(self, report: Report, pool: DrawPool) -> None:
        """Have ``pool`` draw every figure of ``report`` while this process goes on; the first
        figure asked for waits for them all (one the pool did not draw is drawn here)."""
        planned: list[tuple[Hashable, _Planned | None]] = []
        for run in report.runs:
            if shows_comparison(run):
                planned.append((("comparison", id(run)), self._comparison(run)))
            for config in run.configurations:
                planned.append((("ramps", id(run), id(config)), self._ramps(run, config)))
                planned.append((("map", id(config)), self._force_map(config)))
        planned += [(("trend", id(trend)), self._trend(trend)) for trend in report.trends]
        jobs = [(key, found.job) for key, found in planned if found is not None]
        pool.submit(jobs, self.image_format)
        self._pool = pool

    def _figure(self, key: Hashable, planned: _Planned | None) -> Figure | None:
        if planned is None:
            return None
        if self._pool is not None:
            self._drawn.update(self._pool.results())
            self._pool = None
        data = self._drawn.pop(key, None)
        if data is None:
            data = planned.job.draw(self._canvases, self.image_format)
        return Figure(planned.title, planned.alt, data, MEDIA_TYPES[self.image_format])

    def comparison(self, run: RunReport) -> Figure:
        """Measured vs predicted bars for every configuration of a run."""
        figure = self._figure(("comparison", id(run)), self._comparison(run))
        assert figure is not None
        return figure

    def ramps(self, run: RunReport, config: ConfigurationResult) -> Figure | None:
        """Every repeat's current ramp and scale force on one time line, windows marked."""
        return self._figure(("ramps", id(run), id(config)), self._ramps(run, config))

    def force_map(self, config: ConfigurationResult) -> Figure | None:
        """The max-|F_x| map of the configuration with its planned and reported pose."""
        return self._figure(("map", id(config)), self._force_map(config))

    def trend(self, trend: Trend) -> Figure:
        """Measured and predicted force per configuration across the runs of one protocol."""
        figure = self._figure(("trend", id(trend)), self._trend(trend))
        assert figure is not None
        return figure

    @staticmethod
    def _comparison(run: RunReport) -> _Planned:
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
        return _Planned(
            "Measured against predicted",
            "Bars per configuration: measured F_x with its 95 % interval, the prediction from "
            "the reported motor states with its tolerance, and the model-only prediction.",
            ComparisonJob(bars),
        )

    @staticmethod
    def _ramps(run: RunReport, config: ConfigurationResult) -> _Planned | None:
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
        return _Planned(
            f"Repeats of {config.name}",
            f"Motor currents and scale force over time for the repeats of {config.name} side "
            "by side, the sampled windows shaded and the samples kept marked.",
            RampsJob(f"{config.name}: repeats", repeats),
        )

    @staticmethod
    def _force_map(config: ConfigurationResult) -> _Planned | None:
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
        return _Planned(
            f"Force map of {config.name}",
            f"Largest |F_x| per N·m over the usable workspace of {config.name}, with the leg at "
            "its planned pose.",
            ForceMapJob(
                config.lengths, FORCE_MAP_RESOLUTION_M, title, planned, _measured_foot(config)
            ),
        )

    @staticmethod
    def _trend(trend: Trend) -> _Planned:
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
        return _Planned(
            f"Trend of {trend.protocol}",
            f"Measured and predicted F_x per configuration across {len(labels)} runs of "
            f"{trend.protocol}.",
            TrendJob(labels, series),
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

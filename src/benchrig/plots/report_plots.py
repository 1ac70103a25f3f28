"""Figures of the pass/fail report, rendered to deterministic SVG bytes.

Inputs are plain numbers and arrays (``benchrig.plots`` does not know the report's types).
Every figure is drawn under one fixed style: DejaVu Sans (bundled with matplotlib) drawn as
paths, a fixed hash salt for SVG ids and no date in the metadata, so the same data always gives
the same bytes. Labels coming from protocols or logs go through ``plot_text`` (no mathtext).
"""

from __future__ import annotations

import io
import math
import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from benchrig.model import LegState, WorkspaceGrid
from benchrig.plots.model_plots import draw_linkage, draw_map

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: The style every report figure is drawn in (part of what makes the SVG bytes reproducible).
STYLE: dict[str, Any] = {
    "svg.hashsalt": "benchrig-report",
    "svg.fonttype": "path",
    "svg.image_inline": True,
    "font.family": ["DejaVu Sans"],
    "font.size": 9.0,
    "figure.dpi": 100.0,
    "savefig.dpi": 100.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "path.simplify": True,
    "legend.fontsize": 8.0,
}
MOTOR_COLOURS = {"A": "#d62728", "D": "#1f77b4"}
MEASURED_COLOUR = "#2b2b2b"
PREDICTED_COLOUR = "#2ca02c"
MODEL_ONLY_COLOUR = "#9e9e9e"
VERDICT_COLOURS = {
    "PASS": "#1a7f37",
    "MARGINAL": "#b7791f",
    "FAIL": "#cf222e",
    "SKIPPED": "#6e7781",
    "ABORTED": "#8250df",
}


#: Control characters: XML (and so SVG, whose comments repeat each label) cannot hold them.
_CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def plot_text(value: object) -> str:
    """A label from a protocol or a log as literal text: one line, ``$`` escaped (no
    mathtext), control characters replaced by U+FFFD."""
    return _CONTROL.sub("\ufffd", " ".join(str(value).split())).replace("$", r"\$")


@contextmanager
def _style() -> Iterator[None]:
    import matplotlib

    with matplotlib.rc_context(cast(Any, STYLE)), warnings.catch_warnings():
        # A name in a script DejaVu Sans lacks draws boxes; that is not an error of the report.
        warnings.filterwarnings("ignore", message=r"Glyph \d+ .*missing from", category=UserWarning)
        yield


def _figure(width_in: float, height_in: float) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), layout="constrained")


def svg_bytes(fig: Figure) -> bytes:
    """The figure as SVG, without a creation date (call inside the report style)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="svg", metadata={"Date": None})
    return buffer.getvalue()


def _finite(value: float | None) -> bool:
    return value is not None and math.isfinite(value)


def _span(upper: float | None, lower: float | None) -> float:
    """upper - lower, or 0 when either is missing (an error bar that is not drawn)."""
    if upper is None or lower is None or not (math.isfinite(upper) and math.isfinite(lower)):
        return 0.0
    return upper - lower


# -- measured vs predicted ----------------------------------------------------------------------


@dataclass(frozen=True)
class ComparisonBar:
    """One configuration of the comparison: measured mean with its 95 % interval, the
    prediction with its tolerance, the model-only prediction, and the verdict."""

    name: str
    verdict: str
    measured_n: float | None
    ci_low_n: float | None
    ci_high_n: float | None
    predicted_n: float | None
    tolerance_n: float | None
    model_only_n: float | None


def comparison_svg(bars: Sequence[ComparisonBar]) -> bytes:
    """Grouped bars per configuration: measured (95 % CI), predicted (± tolerance), model only."""
    with _style():
        fig = _figure(max(8.0, 1.6 * len(bars) + 2.0), 3.8)
        ax = fig.add_subplot(1, 1, 1)
        x = np.arange(len(bars), dtype=float)
        width = 0.26

        def values(attr: str) -> np.ndarray:
            return np.array(
                [getattr(b, attr) if _finite(getattr(b, attr)) else np.nan for b in bars]
            )

        measured = values("measured_n")
        low = np.array([_span(b.measured_n, b.ci_low_n) for b in bars])
        high = np.array([_span(b.ci_high_n, b.measured_n) for b in bars])
        ax.bar(
            x - width,
            np.nan_to_num(measured),
            width,
            color=MEASURED_COLOUR,
            label="measured (95 % CI)",
        )
        ax.errorbar(
            x - width,
            np.nan_to_num(measured),
            yerr=[low, high],
            fmt="none",
            ecolor="#f0a030",
            capsize=4,
            lw=1.5,
        )
        predicted = values("predicted_n")
        tolerance = np.nan_to_num(values("tolerance_n"))
        ax.bar(
            x,
            np.nan_to_num(predicted),
            width,
            color=PREDICTED_COLOUR,
            label="predicted from motor states (± tolerance)",
        )
        ax.errorbar(
            x,
            np.nan_to_num(predicted),
            yerr=tolerance,
            fmt="none",
            ecolor="black",
            capsize=4,
            lw=1.0,
        )
        ax.bar(
            x + width,
            np.nan_to_num(values("model_only_n")),
            width,
            color=MODEL_ONLY_COLOUR,
            hatch="//",
            edgecolor="white",
            label="model only (commanded current)",
        )
        top = np.nanmax(np.concatenate([measured + high, predicted + tolerance, [1.0]]))
        for xi, bar in zip(x, bars, strict=True):
            ax.text(
                xi,
                top * 1.04,
                bar.verdict,
                ha="center",
                va="bottom",
                fontsize=9,
                fontweight="bold",
                color=VERDICT_COLOURS.get(bar.verdict, "black"),
            )
        ax.set_ylim(0.0, top * 1.18)
        ax.set_xticks(x, [plot_text(b.name) for b in bars])
        ax.set_ylabel("F_x at the scale (N)")
        fig.legend(loc="outside lower center", ncols=3, frameon=False)
        return svg_bytes(fig)


# -- each repeat's ramp -------------------------------------------------------------------------


@dataclass(frozen=True)
class RampPanel:
    """One repeat over time (s from its first step): motor currents (reported and commanded),
    the scale force, the sampled windows, the samples kept and the prediction."""

    title: str
    motor_t_s: Mapping[str, np.ndarray]
    current_a: Mapping[str, np.ndarray]
    command_t_s: Mapping[str, np.ndarray] = field(default_factory=dict)
    command_current_a: Mapping[str, np.ndarray] = field(default_factory=dict)
    scale_t_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    scale_n: np.ndarray = field(default_factory=lambda: np.empty(0))
    kept_t_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    kept_n: np.ndarray = field(default_factory=lambda: np.empty(0))
    windows_s: Sequence[tuple[float, float]] = ()
    predicted_n: float | None = None


def _ramp(ax: Axes, panel: RampPanel) -> tuple[list[Any], list[str]]:
    # The later motors' lines are drawn wider and under the earlier ones: where the currents
    # coincide (both at 1 A) motor A's thin line stays visible on D's wide one.
    motors = sorted(panel.current_a)
    for rank, motor in enumerate(motors):
        colour = MOTOR_COLOURS.get(motor, "#444444")
        ax.plot(
            panel.motor_t_s[motor],
            panel.current_a[motor],
            color=colour,
            lw=1.2 + 1.6 * rank,
            zorder=3 + len(motors) - rank,
            label=f"motor {plot_text(motor)} current (reported)",
        )
        if motor in panel.command_current_a and len(panel.command_current_a[motor]):
            ax.plot(
                panel.command_t_s[motor],
                panel.command_current_a[motor],
                color=colour,
                lw=0.9,
                ls="--",
                alpha=0.7,
                label=f"motor {plot_text(motor)} commanded",
            )
    ax.set_xlabel("time from the repeat's start (s)")
    ax.set_ylabel("current (A)")
    for i, (start, end) in enumerate(panel.windows_s):
        ax.axvspan(
            start, end, color="#f0a030", alpha=0.2, label="sampled window" if i == 0 else None
        )
    scale_ax = ax.twinx()
    scale_ax.grid(False)
    if len(panel.scale_t_s):
        scale_ax.plot(
            panel.scale_t_s,
            panel.scale_n,
            ".-",
            color=MEASURED_COLOUR,
            lw=0.8,
            ms=3,
            label="scale force",
        )
    if len(panel.kept_t_s):
        scale_ax.plot(
            panel.kept_t_s,
            panel.kept_n,
            "o",
            color="#f0a030",
            mec="black",
            ms=5,
            label="samples kept",
        )
    predicted = panel.predicted_n
    if predicted is not None and math.isfinite(predicted) and panel.windows_s:
        start = min(w[0] for w in panel.windows_s)
        end = max(w[1] for w in panel.windows_s)
        scale_ax.hlines(
            predicted,
            start,
            end,
            colors=PREDICTED_COLOUR,
            lw=2.0,
            label="predicted (motor states)",
        )
    scale_ax.set_ylabel("scale force (N)")
    peaks = [float(np.nanmax(panel.scale_n))] if np.isfinite(panel.scale_n).any() else []
    if predicted is not None and math.isfinite(predicted):
        peaks.append(predicted)
    scale_ax.set_ylim(0.0, max([*peaks, 1.0]) * 1.15)
    ax.set_title(plot_text(panel.title), fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    more_handles, more_labels = scale_ax.get_legend_handles_labels()
    return handles + more_handles, labels + more_labels


def ramps_svg(panels: Sequence[RampPanel], columns: int = 3) -> bytes:
    """Every repeat of one configuration, one panel each, legend in the first."""
    with _style():
        cols = max(1, min(columns, len(panels)))
        rows = max(1, math.ceil(len(panels) / cols))
        fig = _figure(max(4.6 * cols, 7.0), 3.0 * rows + 0.6)
        legend: dict[str, Any] = {}
        for i, panel in enumerate(panels):
            handles, labels = _ramp(fig.add_subplot(rows, cols, i + 1), panel)
            for handle, label in zip(handles, labels, strict=True):
                legend.setdefault(label, handle)
        fig.legend(
            list(legend.values()),
            list(legend),
            loc="outside lower center",
            ncols=4,
            frameon=False,
            fontsize=7,
        )
        return svg_bytes(fig)


# -- force map with the pose --------------------------------------------------------------------


def force_map_svg(
    grid: WorkspaceGrid,
    title: str,
    planned: LegState | None,
    measured_foot_m: tuple[float, float] | None = None,
) -> bytes:
    """The max-|F_x| map (N per N·m) over the usable workspace, the leg drawn at its planned
    pose and the foot where the reported joint angles put it."""
    with _style():
        fig = _figure(5.4, 4.2)
        ax = fig.add_subplot(1, 1, 1)
        draw_map(ax, grid, grid.max_fx_per_nm, "viridis", "max |F_x| per N·m (N/(N·m))")
        if planned is not None and bool(np.all(planned.reachable)):
            draw_linkage(ax, grid.lengths, planned, label="planned pose")
        if measured_foot_m is not None and all(math.isfinite(v) for v in measured_foot_m):
            ax.plot(
                [measured_foot_m[0]],
                [measured_foot_m[1]],
                "o",
                mfc="none",
                mec="#ff00ff",  # magenta: seen on every viridis colour and on white
                mew=2.0,
                ms=10,
                zorder=5,
                label="foot from reported angles",
            )
        ax.set_title(plot_text(title), fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="lower left", fontsize=7, framealpha=0.9)
        return svg_bytes(fig)


# -- trend across runs --------------------------------------------------------------------------


@dataclass(frozen=True)
class TrendSeries:
    """One configuration across runs (NaN where a run has no value)."""

    name: str
    measured_n: Sequence[float]
    half_width_n: Sequence[float]
    predicted_n: Sequence[float]


def trend_svg(run_labels: Sequence[str], series: Sequence[TrendSeries]) -> bytes:
    """Measured (95 % CI) and predicted force per configuration, runs in time order."""
    import matplotlib

    with _style():
        fig = _figure(max(5.0, 0.9 * len(run_labels) + 3.0), 3.6)
        ax = fig.add_subplot(1, 1, 1)
        x = np.arange(len(run_labels), dtype=float)
        cycle = matplotlib.colormaps["tab10"]
        for i, item in enumerate(series):
            colour = cycle(i % 10)
            ax.errorbar(
                x,
                np.asarray(item.measured_n, dtype=float),
                yerr=np.nan_to_num(np.asarray(item.half_width_n, dtype=float)),
                fmt="o-",
                color=colour,
                capsize=3,
                label=f"{plot_text(item.name)} measured",
            )
            ax.plot(
                x,
                np.asarray(item.predicted_n, dtype=float),
                "s--",
                color=colour,
                ms=4,
                alpha=0.7,
                label=f"{plot_text(item.name)} predicted",
            )
        ax.set_xticks(x, [plot_text(label) for label in run_labels], rotation=20, ha="right")
        ax.set_ylabel("F_x at the scale (N)")
        ax.legend(fontsize=7, framealpha=0.9)
        return svg_bytes(fig)

"""Figures of the pass/fail report, rendered to reproducible image bytes.

Inputs are plain numbers and arrays (``benchrig.plots`` does not know the report's types). The
style, the fixed layout and the rendering are ``benchrig.plots.canvas``; the repeats' time line
is ``benchrig.plots.ramps``. A ``ForceMapCanvas`` draws every map of a report on one figure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from benchrig.model import LegState, WorkspaceGrid
from benchrig.plots.canvas import (
    ImageFormat,
    Margins,
    new_figure,
    place_axes,
    plot_text,
    render,
    report_style,
)
from benchrig.plots.model_plots import LinkageArtists, map_limits
from benchrig.plots.ramps import MEASURED_COLOUR, PREDICTED_COLOUR

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.contour import QuadContourSet

MODEL_ONLY_COLOUR = "#9e9e9e"
VERDICT_COLOURS = {
    "PASS": "#1a7f37",
    "MARGINAL": "#b7791f",
    "FAIL": "#cf222e",
    "SKIPPED": "#6e7781",
    "ABORTED": "#8250df",
}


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


_COMPARISON_MARGINS = Margins(left=0.7, right=0.2, bottom=0.75, top=0.15)


def comparison_image(bars: Sequence[ComparisonBar], image_format: ImageFormat) -> bytes:
    """Grouped bars per configuration: measured (95 % CI), predicted (± tolerance), model only."""
    with report_style():
        fig = new_figure(max(8.0, 1.6 * len(bars) + 2.0), 3.8)
        ax = place_axes(fig, _COMPARISON_MARGINS)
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
        fig.legend(loc="lower center", bbox_to_anchor=(0.5, 0.0), ncols=3, frameon=False)
        return render(fig, image_format)


# -- force map with the pose --------------------------------------------------------------------

_MAP_SIZE_IN = (5.4, 4.2)
_MAP_MARGINS = Margins(left=0.75, right=1.05, bottom=0.5, top=0.3)
_COLOURBAR_RECT_IN = (4.55, 0.5, 0.14, 3.4)  # left, bottom, width, height


class ForceMapCanvas:
    """The max-|F_x| map (N per N·m) over the usable workspace, the leg at its planned pose and
    the foot where the reported joint angles put it; one figure for every map of a report."""

    def __init__(self) -> None:
        with report_style():
            self.fig = new_figure(*_MAP_SIZE_IN)
            self.ax = place_axes(self.fig, _MAP_MARGINS)
            width, height = _MAP_SIZE_IN
            left, bottom, bar_width, bar_height = _COLOURBAR_RECT_IN
            cax = self.fig.add_axes(
                (left / width, bottom / height, bar_width / width, bar_height / height)
            )
            self.image = self.ax.imshow(
                np.zeros((2, 2)), origin="lower", cmap="viridis", interpolation="nearest"
            )
            self.colourbar = self.fig.colorbar(self.image, cax=cax)
            self.colourbar.set_label("max |F_x| per N·m (N/(N·m))")
            self.outline: QuadContourSet | None = None
            self.leg = LinkageArtists(self.ax, label="planned pose")
            self.foot = self.ax.plot(
                [],
                [],
                "o",
                mfc="none",
                mec="#ff00ff",  # magenta: seen on every viridis colour and on white
                mew=2.0,
                ms=10,
                zorder=5,
                label="foot from reported angles",
            )[0]
            self.ax.set_xlabel("x (m)")
            self.ax.set_ylabel("y (m)")
            self.ax.set_aspect("equal")
        self.legend: Artist | None = None

    def draw(
        self,
        grid: WorkspaceGrid,
        title: str,
        planned: LegState | None,
        measured_foot_m: tuple[float, float] | None,
        image_format: ImageFormat,
    ) -> bytes:
        """One configuration's map, as ``image_format`` bytes."""
        with report_style():
            values = grid.max_fx_per_nm
            x0, x1, y0, y1 = grid.extent_m
            self.image.set_data(values)
            self.image.set_extent((x0, x1, y0, y1))
            self.image.set_clim(*map_limits(values))
            self.colourbar.update_normal(self.image)
            self.ax.set_xlim(x0, x1)
            self.ax.set_ylim(y0, y1)
            if self.outline is not None:
                self.outline.remove()
                self.outline = None
            if grid.usable.any():
                self.outline = self.ax.contour(
                    grid.xs,
                    grid.ys,
                    grid.usable.astype(float),
                    levels=[0.5],
                    colors="black",
                    linewidths=0.8,
                )
            shown = planned is not None and bool(np.all(planned.reachable))
            self.leg.show(grid.lengths, planned if shown else None)
            foot = measured_foot_m
            has_foot = foot is not None and all(math.isfinite(v) for v in foot)
            if foot is not None and has_foot:
                self.foot.set_data([foot[0]], [foot[1]])
            self.foot.set_visible(has_foot)
            self.ax.set_title(plot_text(title), fontsize=9, y=1.0, pad=6)
            if self.legend is not None:
                self.legend.remove()
                self.legend = None
            if shown or has_foot:
                self.legend = self.ax.legend(loc="lower left", fontsize=7, framealpha=0.9)
            return render(self.fig, image_format)


# -- trend across runs --------------------------------------------------------------------------


@dataclass(frozen=True)
class TrendSeries:
    """One configuration across runs (NaN where a run has no value)."""

    name: str
    measured_n: Sequence[float]
    half_width_n: Sequence[float]
    predicted_n: Sequence[float]


_TREND_MARGINS = Margins(left=0.7, right=0.2, bottom=1.0, top=0.15)


def trend_image(
    run_labels: Sequence[str], series: Sequence[TrendSeries], image_format: ImageFormat
) -> bytes:
    """Measured (95 % CI) and predicted force per configuration, runs in time order."""
    import matplotlib

    with report_style():
        fig = new_figure(max(5.0, 0.9 * len(run_labels) + 3.0), 3.6)
        ax = place_axes(fig, _TREND_MARGINS)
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
        return render(fig, image_format)

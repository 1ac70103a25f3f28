"""The repeats of one configuration on one time line: motor currents and the scale force.

One panel per configuration (not one per repeat): the repeats side by side at their times from
the configuration's first repeat, separated by thin lines and labelled above the axes, the
sampled windows shaded, the samples kept marked and each repeat's prediction drawn over its
windows. Every series is decimated to the pixel width (M4), and one ``RampCanvas`` draws every
configuration of a report on the same figure objects, setting all that it shows each time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from benchrig.plots.canvas import (
    ImageFormat,
    Margins,
    new_figure,
    place_axes,
    plot_text,
    render,
    report_style,
)
from benchrig.plots.decimate import m4

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.text import Text

MOTOR_COLOURS = {"A": "#d62728", "D": "#1f77b4"}
MEASURED_COLOUR = "#2b2b2b"
PREDICTED_COLOUR = "#2ca02c"
WINDOW_COLOUR = "#f0a030"
_OTHER_MOTOR_COLOUR = "#444444"

WIDTH_IN = 11.0
HEIGHT_IN = 3.7
MARGINS = Margins(left=0.65, right=0.7, bottom=1.0, top=0.5)
_X_PAD = 0.01  # of the span, each side


@dataclass(frozen=True)
class RampRepeat:
    """One repeat: its series in s from its own first step, and ``offset_s``, where that first
    step is on the configuration's time line."""

    label: str
    offset_s: float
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


def _joined(parts: Sequence[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Series end to end, a NaN between them so that the line breaks."""
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    for x, y in parts:
        if len(x):
            xs += [np.asarray(x, dtype=float), np.array([np.nan])]
            ys += [np.asarray(y, dtype=float), np.array([np.nan])]
    if not xs:
        return np.empty(0), np.empty(0)
    return np.concatenate(xs[:-1]), np.concatenate(ys[:-1])


def _span(repeats: Sequence[RampRepeat]) -> tuple[float, float]:
    """The configuration's time line: from the first to the last thing drawn, s."""
    points: list[float] = []
    for r in repeats:
        for series in (*r.motor_t_s.values(), *r.command_t_s.values(), r.scale_t_s):
            if len(series):
                points += [r.offset_s + float(np.min(series)), r.offset_s + float(np.max(series))]
        points += [r.offset_s + t for window in r.windows_s for t in window]
    if not points:
        return 0.0, 1.0
    lo, hi = min(points), max(points)
    pad = _X_PAD * (hi - lo) if hi > lo else 0.5
    return lo - pad, hi + pad


class RampCanvas:
    """One figure, reused for every configuration of a report (drawing is what costs)."""

    def __init__(self) -> None:
        with report_style():
            from matplotlib.collections import LineCollection, PolyCollection

            self.fig = new_figure(WIDTH_IN, HEIGHT_IN)
            self.ax = place_axes(self.fig, MARGINS)
            self.scale_ax = self.ax.twinx()
            self.scale_ax.grid(False)
            blend = self.ax.get_xaxis_transform()
            self.windows: PolyCollection = PolyCollection(
                [], facecolors=WINDOW_COLOUR, alpha=0.2, edgecolors="none", transform=blend
            )
            self.ax.add_collection(self.windows, autolim=False)
            self.separators: LineCollection = LineCollection(
                [], colors="#8c959f", linewidths=0.6, transform=blend
            )
            self.ax.add_collection(self.separators, autolim=False)
            self.predicted: LineCollection = LineCollection(
                [], colors=PREDICTED_COLOUR, linewidths=2.0
            )
            self.scale_ax.add_collection(self.predicted, autolim=False)
            self.scale_line: Line2D = self.scale_ax.plot(
                [], [], ".-", color=MEASURED_COLOUR, lw=0.8, ms=3
            )[0]
            self.kept_line: Line2D = self.scale_ax.plot(
                [], [], "o", color=WINDOW_COLOUR, mec="black", ms=5
            )[0]
            self.title: Text = self.fig.text(
                MARGINS.left / WIDTH_IN, 1 - 0.12 / HEIGHT_IN, "", va="top", fontsize=9
            )
            self.ax.set_xlabel("time from the configuration's first repeat (s)")
            self.ax.set_ylabel("current (A)")
            self.scale_ax.set_ylabel("scale force (N)")
        self.motor_lines: dict[str, tuple[Line2D, Line2D]] = {}
        self.labels: list[Text] = []
        self.legend: Artist | None = None

    @property
    def columns(self) -> int:
        """Pixel columns of the axes: what a series is decimated to."""
        return round((WIDTH_IN - MARGINS.left - MARGINS.right) * float(self.fig.dpi))

    def draw(self, title: str, repeats: Sequence[RampRepeat], image_format: ImageFormat) -> bytes:
        """The figure of one configuration, as ``image_format`` bytes."""
        with report_style():
            lo, hi = _span(repeats)
            self.title.set_text(plot_text(title))
            handles = self._currents(repeats, lo, hi)
            handles += self._windows(repeats)
            handles += self._scale(repeats, lo, hi)
            self._repeat_marks(repeats)
            self.ax.set_xlim(lo, hi)
            self.ax.relim(visible_only=True)
            self.ax.autoscale_view(scalex=False)
            self._legend(handles)
            return render(self.fig, image_format)

    def _motor_lines(self, motor: str) -> tuple[Line2D, Line2D]:
        lines = self.motor_lines.get(motor)
        if lines is None:
            colour = MOTOR_COLOURS.get(motor, _OTHER_MOTOR_COLOUR)
            # Later motors wider and lower: where the currents coincide (both at 1 A) motor
            # A's thin line stays visible on D's wide one.
            rank = sorted(MOTOR_COLOURS).index(motor) if motor in MOTOR_COLOURS else 2
            reported = self.ax.plot([], [], color=colour, lw=1.2 + 1.6 * rank, zorder=5 - rank)[0]
            commanded = self.ax.plot([], [], color=colour, lw=0.9, ls="--", alpha=0.7)[0]
            lines = self.motor_lines[motor] = (reported, commanded)
        return lines

    def _currents(
        self, repeats: Sequence[RampRepeat], lo: float, hi: float
    ) -> list[tuple[Artist, str]]:
        motors = sorted({m for r in repeats for m in r.current_a} | set(self.motor_lines))
        handles: list[tuple[Artist, str]] = []
        for motor in motors:
            reported, commanded = self._motor_lines(motor)
            name = plot_text(motor)
            for line, times, values, label in (
                (reported, "motor_t_s", "current_a", f"motor {name} current (reported)"),
                (commanded, "command_t_s", "command_current_a", f"motor {name} commanded"),
            ):
                x, y = self._series(repeats, times, values, motor, lo, hi)
                line.set_data(x, y)
                line.set_visible(len(x) > 0)
                if len(x):
                    handles.append((line, label))
        return handles

    def _series(
        self,
        repeats: Sequence[RampRepeat],
        times: str,
        values: str,
        motor: str,
        lo: float,
        hi: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        parts = []
        for r in repeats:
            t = getattr(r, times).get(motor)
            v = getattr(r, values).get(motor)
            if t is not None and v is not None and len(t):
                parts.append(m4(r.offset_s + np.asarray(t, dtype=float), v, lo, hi, self.columns))
        return _joined(parts)

    def _windows(self, repeats: Sequence[RampRepeat]) -> list[tuple[Artist, str]]:
        boxes = [
            [
                (r.offset_s + a, 0.0),
                (r.offset_s + b, 0.0),
                (r.offset_s + b, 1.0),
                (r.offset_s + a, 1.0),
            ]
            for r in repeats
            for a, b in r.windows_s
        ]
        self.windows.set_verts(boxes)
        return [(self.windows, "sampled window")] if boxes else []

    def _scale(
        self, repeats: Sequence[RampRepeat], lo: float, hi: float
    ) -> list[tuple[Artist, str]]:
        handles: list[tuple[Artist, str]] = []
        x, y = _joined(
            [m4(r.offset_s + r.scale_t_s, r.scale_n, lo, hi, self.columns) for r in repeats]
        )
        self.scale_line.set_data(x, y)
        self.scale_line.set_visible(len(x) > 0)
        if len(x):
            handles.append((self.scale_line, "scale force"))
        kx, ky = _joined([(r.offset_s + r.kept_t_s, r.kept_n) for r in repeats])
        self.kept_line.set_data(kx, ky)
        self.kept_line.set_visible(len(kx) > 0)
        if len(kx):
            handles.append((self.kept_line, "samples kept"))
        segments = [
            [
                (r.offset_s + min(w[0] for w in r.windows_s), r.predicted_n),
                (r.offset_s + max(w[1] for w in r.windows_s), r.predicted_n),
            ]
            for r in repeats
            if r.predicted_n is not None and math.isfinite(r.predicted_n) and r.windows_s
        ]
        self.predicted.set_segments(segments)
        if segments:
            handles.append((self.predicted, "predicted (motor states)"))
        peaks = [float(np.nanmax(r.scale_n)) for r in repeats if np.isfinite(r.scale_n).any()]
        peaks += [float(s[0][1]) for s in segments]
        self.scale_ax.set_ylim(0.0, max([*peaks, 1.0]) * 1.15)
        return handles

    def _repeat_marks(self, repeats: Sequence[RampRepeat]) -> None:
        """A thin line where each repeat starts, its label above the axes."""
        for label in self.labels:
            label.remove()
        self.labels = []
        starts = [r.offset_s for r in repeats]
        self.separators.set_segments([[(x, 0.0), (x, 1.0)] for x in starts[1:]])
        blend = self.ax.get_xaxis_transform()
        ends = [*starts[1:], None]
        for r, end in zip(repeats, ends, strict=True):
            stop = end if end is not None else _span([r])[1]
            self.labels.append(
                self.ax.text(
                    (r.offset_s + stop) / 2,
                    1.01,
                    plot_text(r.label),
                    transform=blend,
                    ha="center",
                    va="bottom",
                    fontsize=7.5,
                    color="#57606a",
                )
            )

    def _legend(self, handles: list[tuple[Artist, str]]) -> None:
        if self.legend is not None:
            self.legend.remove()
        self.legend = self.fig.legend(
            [h for h, _ in handles],
            [label for _, label in handles],
            loc="lower center",
            bbox_to_anchor=(0.5, 0.0),
            ncols=4,
            frameon=False,
            fontsize=7,
        )

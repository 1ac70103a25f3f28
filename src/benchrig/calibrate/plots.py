"""The calibration's figures: measured against fitted force per sample, and the residuals
against the current and against the configuration (PNG), because people would rather look."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchrig.calibrate.fit import Fit
from benchrig.calibrate.samples import SampleSet
from benchrig.files import write_atomic
from benchrig.plots.canvas import Margins, new_figure, place_axes, plot_text, render, report_style

_MARGINS = Margins(left=0.75, right=0.2, bottom=0.55, top=0.35)
FIGURES = ("measured_vs_fitted.png", "residuals_vs_current.png", "residuals_vs_configuration.png")


def _currents_a(samples: SampleSet) -> np.ndarray:
    """Each sample's current level: the mean magnitude of the two motors' currents."""
    parts = [(np.abs(g.current_a["A"]) + np.abs(g.current_a["D"])) / 2 for g in samples.groups]
    return np.concatenate(parts) if parts else np.empty(0)


def _configuration_index(samples: SampleSet) -> tuple[np.ndarray, tuple[str, ...]]:
    names = samples.configurations
    index = [np.full(len(g), names.index(g.configuration)) for g in samples.groups]
    return (np.concatenate(index) if index else np.empty(0)), names


def _measured_vs_fitted(samples: SampleSet, found: Fit) -> bytes:
    measured = samples.measured_n()
    fig = new_figure(5.0, 4.0)
    ax = place_axes(fig, _MARGINS)
    ax.scatter(found.predicted_n, measured, s=8, alpha=0.6)
    top = float(np.nanmax([*measured, *found.predicted_n, 1.0]))
    ax.plot([0.0, top], [0.0, top], color="black", linewidth=0.8, label="measured = fitted")
    ax.set_xlabel("fitted force (N)")
    ax.set_ylabel("measured force (N)")
    ax.set_title(f"{len(measured)} samples, residual RMS {found.residual_rms_n:.3f} N")
    ax.legend(loc="upper left")
    return render(fig, "png")


def _residuals_vs(x: np.ndarray, found: Fit, label: str, ticks: tuple[str, ...] = ()) -> bytes:
    fig = new_figure(5.0, 3.5)
    ax = place_axes(fig, _MARGINS)
    jitter = 0.08 * np.sin(np.arange(len(x)) * 12.9898) if ticks else 0.0
    ax.scatter(x + jitter, found.residuals_n, s=8, alpha=0.6)
    ax.axhline(0.0, color="black", linewidth=0.8)
    ax.set_xlabel(label)
    ax.set_ylabel("measured - fitted (N)")
    if ticks:
        ax.set_xticks(range(len(ticks)), [plot_text(t) for t in ticks])
    return render(fig, "png")


def write_plots(folder: Path, samples: SampleSet, found: Fit) -> list[Path]:
    """Write the three figures into ``folder`` (created); returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    index, names = _configuration_index(samples)
    with report_style():
        images = (
            _measured_vs_fitted(samples, found),
            _residuals_vs(_currents_a(samples), found, "current (A, mean of both motors)"),
            _residuals_vs(index, found, "configuration", names),
        )
    paths = []
    for name, data in zip(FIGURES, images, strict=True):
        path = folder / name
        write_atomic(path, data)
        paths.append(path)
    return paths

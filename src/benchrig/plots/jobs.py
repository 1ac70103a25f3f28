"""The report's figures as jobs of plain data, drawn here or by forked workers on other cores.

A job holds what one figure shows (numbers, arrays, link lengths: ``benchrig.plots`` and
``benchrig.model`` types only, so that a worker needs neither pandas nor the report's code) and
draws it on a ``Canvases``, the reused figure objects. A figure's bytes depend on its job alone,
not on the figures drawn before it on the same canvas, so the same report is byte-identical
whichever process drew which figure. ``DrawPool`` forks its worker before the report is
analysed: it loads matplotlib on the other core meanwhile, then draws half of the figures and
a process forked from it (matplotlib already loaded: no second import) the other half.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field

from benchrig.forked import ForkedCall
from benchrig.model import LegState, LinkLengths, WorkspaceGrid, workspace
from benchrig.plots.canvas import ImageFormat, load_matplotlib
from benchrig.plots.ramps import RampCanvas, RampRepeat
from benchrig.plots.report_plots import (
    ComparisonBar,
    ForceMapCanvas,
    TrendSeries,
    comparison_image,
    trend_image,
)


@dataclass
class Canvases:
    """The figure objects and workspace grids one process draws a report's figures with."""

    ramps: RampCanvas | None = None
    maps: ForceMapCanvas | None = None
    grids: dict[tuple[LinkLengths, float], WorkspaceGrid] = field(default_factory=dict)

    def grid(self, lengths: LinkLengths, resolution_m: float) -> WorkspaceGrid:
        """The workspace grid of a geometry (computed once)."""
        key = (lengths, resolution_m)
        if key not in self.grids:
            self.grids[key] = workspace(lengths, resolution_m)
        return self.grids[key]


@dataclass(frozen=True)
class ComparisonJob:
    """Measured against predicted bars of a run's configurations."""

    bars: Sequence[ComparisonBar]
    cost: float = 1.0

    def draw(self, canvases: Canvases, image_format: ImageFormat) -> bytes:
        """The figure's bytes."""
        return comparison_image(self.bars, image_format)


@dataclass(frozen=True)
class RampsJob:
    """A configuration's repeats on one time line."""

    title: str
    repeats: Sequence[RampRepeat]
    cost: float = 1.2

    def draw(self, canvases: Canvases, image_format: ImageFormat) -> bytes:
        """The figure's bytes."""
        if canvases.ramps is None:
            canvases.ramps = RampCanvas()
        return canvases.ramps.draw(self.title, self.repeats, image_format)


@dataclass(frozen=True)
class ForceMapJob:
    """A geometry's max-|F_x| map with the planned pose and the foot where it was measured."""

    lengths: LinkLengths
    resolution_m: float
    title: str
    planned: LegState | None
    measured_foot_m: tuple[float, float] | None
    cost: float = 1.4

    def draw(self, canvases: Canvases, image_format: ImageFormat) -> bytes:
        """The figure's bytes."""
        if canvases.maps is None:
            canvases.maps = ForceMapCanvas()
        grid = canvases.grid(self.lengths, self.resolution_m)
        return canvases.maps.draw(
            grid, self.title, self.planned, self.measured_foot_m, image_format
        )


@dataclass(frozen=True)
class TrendJob:
    """Measured and predicted force per configuration across runs."""

    run_labels: Sequence[str]
    series: Sequence[TrendSeries]
    cost: float = 1.0

    def draw(self, canvases: Canvases, image_format: ImageFormat) -> bytes:
        """The figure's bytes."""
        return trend_image(self.run_labels, self.series, image_format)


FigureJob = ComparisonJob | RampsJob | ForceMapJob | TrendJob
_KIND_ORDER = (ForceMapJob, RampsJob, ComparisonJob, TrendJob)


def draw_jobs(jobs: Sequence[FigureJob], image_format: ImageFormat) -> list[bytes]:
    """Every job's figure, in order, on canvases of this process's own."""
    canvases = Canvases()
    return [job.draw(canvases, image_format) for job in jobs]


def draw_on_two_cores(jobs: Sequence[FigureJob], image_format: ImageFormat) -> list[bytes]:
    """``draw_jobs``, half of the jobs by cost in a process forked from this one (matplotlib
    loaded once, before the fork), where one can be."""
    mine, theirs = _halves(jobs)
    helper = ForkedCall.start(draw_jobs) if mine and theirs else None
    if helper is None:
        return draw_jobs(jobs, image_format)
    helper.submit([jobs[i] for i in theirs], image_format)
    drawn = dict(zip(mine, draw_jobs([jobs[i] for i in mine], image_format), strict=True))
    found = helper.result()
    if found is None or len(found) != len(theirs):
        found = draw_jobs([jobs[i] for i in theirs], image_format)
    drawn.update(zip(theirs, found, strict=True))
    return [drawn[i] for i in range(len(jobs))]


def _halves(jobs: Sequence[FigureJob]) -> tuple[list[int], list[int]]:
    """Job indices in two shares of about equal cost, each kind of figure kept together as far
    as the balance allows (a process draws on a figure object of its own per kind, and
    building one costs as much as a draw): the jobs in kind order, cut where the first share's
    cost comes nearest to half."""
    order = sorted(range(len(jobs)), key=lambda i: _KIND_ORDER.index(type(jobs[i])))
    total = sum(job.cost for job in jobs)
    cut, best, running = 0, math.inf, 0.0
    for k, i in enumerate(order[:-1], start=1):
        running += jobs[i].cost
        if abs(running - total / 2) < best:
            cut, best = k, abs(running - total / 2)
    return sorted(order[:cut]), sorted(order[cut:])


class DrawPool:
    """A forked worker that loads matplotlib at once and draws the figure jobs it is given on
    two cores (``draw_on_two_cores``); a job it did not draw is left to the caller."""

    def __init__(self, worker: ForkedCall[list[bytes]]) -> None:
        self.worker: ForkedCall[list[bytes]] | None = worker
        self._keys: list[Hashable] = []

    @classmethod
    def start(cls) -> DrawPool | None:
        """A pool whose worker loads matplotlib now, or None where none can be forked."""
        worker = ForkedCall.start(draw_on_two_cores, prepare=load_matplotlib)
        return cls(worker) if worker is not None else None

    def submit(self, jobs: Sequence[tuple[Hashable, FigureJob]], image_format: ImageFormat) -> None:
        """Hand the ``(key, job)`` pairs to the worker (once)."""
        if self.worker is not None:
            self.worker.submit([job for _, job in jobs], image_format)
            self._keys = [key for key, _ in jobs]

    def results(self) -> dict[Hashable, bytes]:
        """The drawn figures by key (waiting for the worker); the pool is then done."""
        found = self.worker.result() if self.worker is not None else None
        self.close()
        if found is None or len(found) != len(self._keys):
            return {}
        return dict(zip(self._keys, found, strict=True))

    def close(self) -> None:
        """Stop and reap the worker (one without work sees its arguments end)."""
        if self.worker is not None:
            self.worker.close()
        self.worker = None

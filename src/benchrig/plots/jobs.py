"""The report's figures as jobs of plain data, drawn here or by forked workers on other cores.

A job holds what one figure shows (numbers, arrays, link lengths: ``benchrig.plots`` and
``benchrig.model`` types only, so that a worker needs neither pandas nor the report's code) and
draws it on a ``Canvases``, the reused figure objects. A figure's bytes depend on its job alone,
not on the figures drawn before it on the same canvas, so the same report is byte-identical
whichever process drew which figure. ``DrawPool`` forks its workers before the report is
analysed: they load matplotlib on the other core meanwhile, then each draws a share.
"""

from __future__ import annotations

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

#: Workers of a pool: the report's figures split in two about evenly (seven for a pull test).
POOL_WORKERS = 2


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


def draw_jobs(jobs: Sequence[FigureJob], image_format: ImageFormat) -> list[bytes]:
    """Every job's figure, in order, on canvases of this process's own."""
    canvases = Canvases()
    return [job.draw(canvases, image_format) for job in jobs]


def _shares(costs: Sequence[float], workers: int) -> list[list[int]]:
    """Job indices per worker, the costliest first to the least loaded (ties: the first)."""
    loads = [0.0] * workers
    shares: list[list[int]] = [[] for _ in range(workers)]
    for i in sorted(range(len(costs)), key=lambda i: -costs[i]):
        w = loads.index(min(loads))
        shares[w].append(i)
        loads[w] += costs[i]
    return [sorted(share) for share in shares]


class DrawPool:
    """Forked workers that draw figure jobs; a job a worker did not draw (it failed or there
    was none) is left to the caller."""

    def __init__(self, workers: list[ForkedCall[list[bytes]]]) -> None:
        self.workers = workers
        self._keys: list[list[Hashable]] = []

    @classmethod
    def start(cls, workers: int = POOL_WORKERS) -> DrawPool | None:
        """A pool of workers loading matplotlib now, or None where none can be forked."""
        started = []
        for _ in range(workers):
            call = ForkedCall.start(draw_jobs, prepare=load_matplotlib)
            if call is None:
                break
            started.append(call)
        return cls(started) if started else None

    def submit(self, jobs: Sequence[tuple[Hashable, FigureJob]], image_format: ImageFormat) -> None:
        """Split ``(key, job)`` pairs between the workers (each gets its share once)."""
        shares = _shares([job.cost for _, job in jobs], len(self.workers))
        for worker, share in zip(self.workers, shares, strict=True):
            worker.submit([jobs[i][1] for i in share], image_format)
            self._keys.append([jobs[i][0] for i in share])

    def results(self) -> dict[Hashable, bytes]:
        """The drawn figures by key (waiting for the workers); the pool is then done."""
        drawn: dict[Hashable, bytes] = {}
        for worker, keys in zip(self.workers, self._keys, strict=False):
            found = worker.result()
            if found is not None and len(found) == len(keys):
                drawn.update(zip(keys, found, strict=True))
        self.close()
        return drawn

    def close(self) -> None:
        """Stop and reap every worker (those without work see their arguments end)."""
        for worker in self.workers:
            worker.close()
        self.workers = []

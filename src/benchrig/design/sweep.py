"""Run a design sweep on a dask.distributed client: batches of designs as tasks, a bounded
window of tasks in flight, each finished batch written as its own Parquet part by the client
(so workers need no shared disk) as soon as it arrives."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchrig.design.cluster import distributed, worker_count
from benchrig.design.evaluate import evaluate_batch
from benchrig.design.space import DesignSpace, IntArray, SweepSettings, batches
from benchrig.design.store import open_output, write_part

#: Designs per task by default: ~1 s of work per task at 2 mm, small enough to lose little on a
#: kill, large enough that scheduling costs nothing next to the maths.
DEFAULT_BATCH = 16
#: Tasks in flight per worker (keeps every worker busy without queueing the whole sweep).
IN_FLIGHT_PER_WORKER = 3


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did: designs in the space, already present, evaluated now, wall time."""

    designs: int
    skipped: int
    evaluated: int
    elapsed_s: float
    workers: int

    @property
    def designs_per_s(self) -> float:
        """Evaluated designs per second of wall time."""
        return self.evaluated / self.elapsed_s if self.elapsed_s > 0 else float("nan")


def sweep_metadata(space: DesignSpace, settings: SweepSettings) -> dict[str, Any]:
    """What a resumed sweep must match."""
    return {"settings": settings.as_dict(), "space": space.describe()}


@dataclass(frozen=True)
class SweepPlan:
    """A sweep ready to run: its output opened, the designs still to evaluate."""

    space: DesignSpace
    settings: SweepSettings
    out: Path
    todo: IntArray
    table: IntArray

    @property
    def already_done(self) -> int:
        """Designs present in the output before this run."""
        return self.space.size - self.todo.size


def plan_sweep(
    space: DesignSpace, settings: SweepSettings, out: Path, resume: bool = False
) -> SweepPlan:
    """Open ``out`` (refusing to overwrite, checking a resume matches) and list the designs left."""
    done = open_output(out, sweep_metadata(space, settings), resume)
    ids = np.arange(space.size, dtype=np.int64)
    if done:
        ids = ids[~np.isin(ids, np.fromiter(done, dtype=np.int64, count=len(done)))]
    return SweepPlan(space, settings, out, ids, space.lengths_um())


def run_sweep(
    client: Any,
    plan: SweepPlan,
    batch_size: int = DEFAULT_BATCH,
    on_batch: Callable[[int], None] | None = None,
) -> SweepOutcome:
    """Evaluate the plan's designs on ``client`` in batches and write each batch as a part;
    ``on_batch(designs)`` is called per written part."""
    if batch_size < 1:
        raise ValueError(f"batch size must be >= 1, got {batch_size}")
    workers = max(1, worker_count(client))
    pending = batches(plan.todo, batch_size)
    started = time.perf_counter()
    running = distributed().as_completed()
    in_flight: list[Any] = []

    def submit_next() -> bool:
        chunk = next(pending, None)
        if chunk is None:
            return False
        future = client.submit(evaluate_batch, plan.settings, chunk, plan.table[chunk], pure=False)
        in_flight.append(future)
        running.add(future)
        return True

    for _ in range(IN_FLIGHT_PER_WORKER * workers):
        if not submit_next():
            break
    evaluated = 0
    try:
        for future in running:
            columns = future.result()
            write_part(plan.out, columns)
            evaluated += len(columns["design_id"])
            in_flight.remove(future)
            if on_batch is not None:
                on_batch(len(columns["design_id"]))
            submit_next()
    finally:
        for future in in_flight:
            future.cancel()
    return SweepOutcome(
        plan.space.size,
        plan.already_done,
        evaluated,
        time.perf_counter() - started,
        workers,
    )

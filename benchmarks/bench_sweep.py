"""Design-sweep benchmark: designs/s on one Dask worker and on all local workers (scaling
ratio, same run), and the per-design cost of the batched evaluation against a plain Python loop
of the same maths one design at a time (``workspace`` + ``best_stance``, what `sim workspace`
and `sim stance` compute), and against calling `benchrig sim workspace` once per design."""

from __future__ import annotations

import contextlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchrig.design import DesignSpace, SweepSettings, evaluate_batch, parse_vary, plan_sweep
from benchrig.design.cluster import default_workers, open_client
from benchrig.design.space import lengths_of
from benchrig.design.sweep import run_sweep
from benchrig.errors import UnreachablePose
from benchrig.model import best_stance, workspace


def _loop(settings: SweepSettings, table: np.ndarray) -> None:
    """One design at a time, the same scores as ``evaluate_batch``."""
    for row in table:
        grid = workspace(lengths_of(row), settings.resolution_m)
        kappa = grid.condition[grid.usable]
        np.nanmedian(kappa)
        with np.errstate(invalid="ignore"):
            np.max(grid.max_fy_per_nm[grid.usable][kappa <= settings.kappa_max], initial=0.0)
        with contextlib.suppress(UnreachablePose):
            best_stance(
                grid.lengths,
                settings.stride_m,
                kappa_max=settings.kappa_max,
                grid=grid,
                clearance_m=settings.clearance_m,
                refine_result=False,
            )


def _on_cluster(space: DesignSpace, settings: SweepSettings, workers: int) -> tuple[float, float]:
    """(cluster start s, designs/s of the sweep once the workers are up)."""
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp, open_client(workers=workers) as client:
        client.wait_for_workers(workers)
        ready = time.perf_counter()
        plan = plan_sweep(space, settings, Path(tmp) / "out.parquet")
        outcome = run_sweep(client, plan)
    return ready - started, outcome.designs_per_s


def run(quick: bool = False) -> dict[str, object]:
    settings = SweepSettings(resolution_m=0.002)
    n_vary = "N=0:20cm:2cm" if not quick else "N=0:20cm:4cm"
    space = DesignSpace.build("baseline", [parse_vary("A=6cm:15cm:1cm"), parse_vary(n_vary)])
    table = space.lengths_um()
    ids = np.arange(space.size)
    sample = table[:: max(1, space.size // 24)]
    t0 = time.perf_counter()
    _loop(settings, sample)
    loop_s = (time.perf_counter() - t0) / len(sample)
    t0 = time.perf_counter()
    for start in range(0, len(sample), 16):
        evaluate_batch(settings, ids[: len(sample[start : start + 16])], sample[start : start + 16])
    batch_s = (time.perf_counter() - t0) / len(sample)
    cli = [sys.executable, "-m", "benchrig", "sim", "workspace", "-c", "baseline"]
    cli += ["--resolution-mm", "2", "--json"]
    t0 = time.perf_counter()
    for _ in range(3):
        subprocess.run(cli, check=True, capture_output=True)
    cli_s = (time.perf_counter() - t0) / 3
    all_workers = default_workers()
    start_1, rate_1 = _on_cluster(space, settings, 1)
    start_all, rate_all = _on_cluster(space, settings, all_workers)
    return {
        "designs": space.size,
        "resolution_mm": 2,
        "loop_s_per_design": round(loop_s, 4),
        "batched_s_per_design": round(batch_s, 4),
        "batched_vs_loop_cost_ratio": round(batch_s / loop_s, 3),
        "cli_sim_workspace_s_per_design": round(cli_s, 3),
        "batched_speedup_vs_cli_loop": round(cli_s / batch_s, 1),
        "dask_1_worker_designs_per_s": round(rate_1, 2),
        "dask_all_workers": all_workers,
        "dask_all_workers_designs_per_s": round(rate_all, 2),
        "scaling_ratio_all_vs_1": round(rate_all / rate_1, 2),
        "cluster_start_s_1_worker": round(start_1, 2),
        "cluster_start_s_all_workers": round(start_all, 2),
    }

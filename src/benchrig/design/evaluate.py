"""Score a batch of designs: usable area, best stance, vertical force and conditioning.

A batch's workspaces are evaluated in one vectorised model call (``benchrig.model.workspaces``);
this is the task a Dask worker runs. Pure NumPy, deterministic: the same batch gives the same
bits on any worker.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from benchrig.design.space import IntArray, SweepSettings, lengths_of, to_um
from benchrig.errors import UnreachablePose
from benchrig.model import LinkLengths, WorkspaceGrid, best_stance
from benchrig.model.workspace import workspaces

STATUS_OK = "ok"
STATUS_NO_STANCE = "no stance fits"
STATUS_UNREACHABLE = "unreachable"

#: Float result columns, in the order of the dataset.
FLOAT_COLUMNS = (
    "area_m2",
    "stance_mean_fx_per_nm",
    "stance_x_start_m",
    "stance_x_end_m",
    "stance_y_m",
    "stance_start_fx_per_nm",
    "max_fy_per_nm",
    "median_condition",
)
LENGTH_COLUMNS = ("A_m", "B_m", "C_m", "D_m", "E_m", "N_m")


def evaluate_batch(
    settings: SweepSettings, ids: IntArray, lengths_um: IntArray
) -> dict[str, NDArray[np.generic]]:
    """One row per design: ``design_id``, the six lengths, the scores, ``status`` and ``reason``."""
    geometries = [lengths_of(row) for row in lengths_um]
    grids = workspaces(geometries, settings.resolution_m, settings.mode)
    floats = {name: np.full(len(ids), np.nan) for name in FLOAT_COLUMNS}
    status: list[str] = []
    reason: list[str] = []
    for i, grid in enumerate(grids):
        row = _score(settings, grid)
        for name, value in row.items():
            if name in floats:
                floats[name][i] = value
        status.append(str(row["status"]))
        reason.append(str(row["reason"]))
    out: dict[str, NDArray[np.generic]] = {"design_id": np.asarray(ids, dtype=np.int64)}
    for j, name in enumerate(LENGTH_COLUMNS):
        out[name] = lengths_um[:, j] / 1_000_000
    out.update(floats)
    out["status"] = np.array(status, dtype=object)
    out["reason"] = np.array(reason, dtype=object)
    return out


def score_geometries(settings: SweepSettings, geometries: Sequence[LinkLengths]) -> Any:
    """``evaluate_batch`` of a few named geometries (presets, a paper's pair) as a DataFrame."""
    import pandas as pd

    table = np.array([[to_um(getattr(g, c[0])) for c in LENGTH_COLUMNS] for g in geometries])
    return pd.DataFrame(evaluate_batch(settings, np.arange(len(geometries)), table))


def _score(settings: SweepSettings, grid: WorkspaceGrid) -> dict[str, float | str]:
    usable = grid.usable
    row: dict[str, float | str] = {"area_m2": grid.area_m2, "reason": ""}
    if not usable.any():
        row["status"] = STATUS_UNREACHABLE
        row["reason"] = "no usable workspace: the foot is never below both elbows"
        return row
    kappa = grid.condition[usable]
    row["median_condition"] = float(np.nanmedian(kappa))
    with np.errstate(invalid="ignore"):
        fy = grid.max_fy_per_nm[usable][(kappa <= settings.kappa_max) & np.isfinite(kappa)]
    row["max_fy_per_nm"] = float(fy.max()) if fy.size else float("nan")
    try:
        stance = best_stance(
            grid.lengths,
            settings.stride_m,
            direction=settings.direction,
            kappa_max=settings.kappa_max,
            grid=grid,
            clearance_m=settings.clearance_m,
            refine_result=settings.refine_stance,
        )
    except UnreachablePose as err:
        row["status"] = STATUS_NO_STANCE
        row["reason"] = str(err)
        return row
    row.update(
        status=STATUS_OK,
        stance_mean_fx_per_nm=stance.mean_fx_per_nm,
        stance_x_start_m=stance.x_start_m,
        stance_x_end_m=stance.x_end_m,
        stance_y_m=stance.y_m,
        stance_start_fx_per_nm=stance.start_fx_per_nm,
    )
    return row

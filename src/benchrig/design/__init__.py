"""Design sweeps of the leg: every combination of link lengths scored on workspace area, stance
force, vertical force and conditioning, run on dask.distributed, written as a Parquet dataset,
and the Pareto front and morphing pairs read from it. Imports only errors, units and model of
benchrig."""

from benchrig.design.evaluate import (
    LENGTH_COLUMNS,
    STATUS_NO_STANCE,
    STATUS_OK,
    STATUS_UNREACHABLE,
    evaluate_batch,
)
from benchrig.design.space import DesignSpace, SweepSettings, Vary, parse_vary
from benchrig.design.store import read_meta, read_results
from benchrig.design.sweep import DEFAULT_BATCH, SweepOutcome, SweepPlan, plan_sweep, run_sweep

__all__ = [
    "DEFAULT_BATCH",
    "LENGTH_COLUMNS",
    "STATUS_NO_STANCE",
    "STATUS_OK",
    "STATUS_UNREACHABLE",
    "DesignSpace",
    "SweepOutcome",
    "SweepPlan",
    "SweepSettings",
    "Vary",
    "evaluate_batch",
    "parse_vary",
    "plan_sweep",
    "read_meta",
    "read_results",
    "run_sweep",
]

"""Helpers for the viz tests: expected values computed from the log tables, independently."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchrig.model import LinkLengths, forward_kinematics
from benchrig.record import BenchLog

ROOT = Path(__file__).resolve().parents[2]
PASS_LOG = ROOT / "fixtures" / "logs" / "quick_pull_pass.mcap"
TRUNCATED_LOG = ROOT / "fixtures" / "logs" / "quick_pull_truncated.mcap"
QUICK_PULL = ROOT / "fixtures" / "protocols" / "quick_pull.yaml"


def latest(times: np.ndarray, values: np.ndarray, t: int):
    """The value in effect at ``t``: the last one stamped at or before it (None if none)."""
    i = int(np.searchsorted(times, t, side="right")) - 1
    return None if i < 0 else values[i]


def geometry_at(log: BenchLog, t: int) -> LinkLengths | None:
    """The geometry in effect at ``t`` from ``/protocol/geometry``."""
    table = log.table("/protocol/geometry")
    i = int(np.searchsorted(table["log_time_ns"].to_numpy(), t, side="right")) - 1
    if i < 0:
        return None
    row = table.iloc[i]
    return LinkLengths(**{k: float(row[f"lengths_m.{k}"]) for k in "ABCDEN"})


def joint_at(log: BenchLog, motor: str, t: int) -> float | None:
    """The reported joint angle of ``motor`` in effect at ``t``."""
    table = log.table(f"/motor/{motor}/state")
    return latest(table["log_time_ns"].to_numpy(), table["joint_angle_rad"].to_numpy(), t)


def foot_at(log: BenchLog, t: int) -> np.ndarray:
    """The measured foot at ``t``: FK of the latest A and D angles in the geometry then."""
    lengths = geometry_at(log, t)
    q_a, q_d = joint_at(log, "A", t), joint_at(log, "D", t)
    assert lengths is not None and q_a is not None and q_d is not None
    return np.asarray(forward_kinematics(lengths, q_a, q_d).foot, dtype=np.float64)


def compare_recordings(a, b, skip: frozenset[str] = frozenset()) -> list[str]:
    """Differences between two ``RrdContents`` (entities, static and temporal rows)."""
    problems: list[str] = []
    left, right = a.entities - skip, b.entities - skip
    if left != right:
        problems.append(
            f"entities differ: only left {sorted(left - right)}, only right {sorted(right - left)}"
        )
    for entity in sorted(left & right):
        for component in sorted(a.components(entity) | b.components(entity)):
            if a.rows(entity, component) != b.rows(entity, component):
                problems.append(f"{entity} {component}: temporal rows differ")
            if a.static(entity, component) != b.static(entity, component):
                problems.append(f"{entity} {component}: static rows differ")
    return problems

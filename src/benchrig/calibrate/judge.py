"""Judge a run log with another rig's values: the same log, the same analysis, the motors'
torque constants and calibrations and the uncertainty budget replaced.

A log keeps what the motors reported (shaft angles and phase currents), so the prediction of
any of its samples can be recomputed with a calibrated rig's values: the report's analysis
(``benchrig.report.analysis.analyse_run``) then judges it with them. This is how a ``pull_force``
run made before the calibration is judged with the calibrated rig; the planned poses and the
planner's own predictions stay as they were planned.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from benchrig.plan import MOTORS
from benchrig.protocol import load_rig
from benchrig.report.analysis import analyse_run
from benchrig.report.source import read_run


@dataclass(frozen=True)
class Judged:
    """One configuration of a log judged with its own rig and with another."""

    log: str
    configuration: str
    verdict_rig: str
    en_rig: float | None
    verdict_calibrated: str
    en_calibrated: float | None


def judge_with_rig(log_path: Path, rig_text: str, rig_where: str) -> tuple[Judged, ...]:
    """Every configuration of ``log_path`` judged with its plan's rig and with ``rig_text``'s."""
    rig = load_rig(Path(rig_where), rig_text.encode("utf-8")).model
    source = read_run(log_path)
    models = rig.motor_models()
    plan = source.plan.model_copy(
        update={
            "torque_constant_nm_per_a": {m: models[m].torque_constant_nm_per_a for m in MOTORS},
            "calibration": {m: models[m].calibration for m in MOTORS},
            "uncertainty": rig.uncertainty.plan_model(rig.scale.resolution),
        }
    )
    before = analyse_run(source)
    after = analyse_run(dataclasses.replace(source, plan=plan))
    return tuple(
        Judged(
            str(log_path),
            old.name,
            old.verdict.value,
            old.comparison.en,
            new.verdict.value,
            new.comparison.en,
        )
        for old, new in zip(before.configurations, after.configurations, strict=True)
    )

"""One calibration from logs to result: gather, fit, hold out, and the JSON scripts read.

``calibrate(logs, request)`` fits the request's parameters on every kept sample; each
``--holdout`` configuration is fitted again without it and judged with that fit. The starting
(nominal) values are the rig's: the one named, else the one attached to the first log.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchrig.calibrate.fit import Fit, Loss, fit
from benchrig.calibrate.holdout import Holdout, holdout
from benchrig.calibrate.judge import Judged, judge_with_rig
from benchrig.calibrate.parameters import BenchValues, FitRequest
from benchrig.calibrate.rig_writer import calibrated_rig_text
from benchrig.calibrate.samples import SampleSet, gather
from benchrig.errors import InputError
from benchrig.plan import PlanUncertainty
from benchrig.protocol import load_rig

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class RigSource:
    """The rig whose values the calibration starts from and which ``--write-rig`` rewrites."""

    text: str
    where: str  # the file, or the log it is attached to
    values: BenchValues
    budget: PlanUncertainty


def rig_source(samples: SampleSet, rig_path: Path | None) -> RigSource:
    """The rig named (``RigError``, exit 2, when it does not load), else the first log's."""
    if rig_path is not None:
        try:
            text = rig_path.read_text(encoding="utf-8")
        except OSError as err:
            raise InputError(f"{rig_path}: cannot read the rig file ({err.strerror})") from None
        rig = load_rig(rig_path).model
        budget = rig.uncertainty.plan_model(rig.scale.resolution)
        return RigSource(
            text, str(rig_path), BenchValues.of_rig(rig.motor_models(), budget), budget
        )
    first = samples.logs[0]
    if first.rig_text is None:
        raise InputError(f"{first.path}: the log has no rig.yaml attachment: name the rig, --rig")
    where = f"{first.path} (its rig.yaml)"
    return RigSource(
        first.rig_text, where, BenchValues.of_rig(samples.motors, samples.budget), samples.budget
    )


@dataclass(frozen=True)
class Calibration:
    """A calibration's result: the samples, the fit on all of them, the holdouts."""

    samples: SampleSet
    rig: RigSource
    fit: Fit
    holdouts: tuple[Holdout, ...]


def calibrate(
    log_paths: Sequence[str | Path],
    request: FitRequest,
    holdouts: Sequence[str] = (),
    rig_path: Path | None = None,
    loss: Loss = "linear",
) -> Calibration:
    """Fit ``request`` on the logs' samples, and every holdout configuration without it."""
    samples = gather(log_paths)
    rig = rig_source(samples, rig_path)
    samples = SampleSet(
        samples.groups, samples.logs, samples.motors, rig.budget, samples.scale_sign
    )
    found = fit(samples, request, rig.values, loss)
    held = tuple(holdout(samples, request, rig.values, c, loss) for c in dict.fromkeys(holdouts))
    return Calibration(samples, rig, found, held)


def calibrated_text(result: Calibration) -> str:
    """The calibrated rig file's text (what ``--write-rig`` writes)."""
    return calibrated_rig_text(result.rig.text, result.fit, result.samples.logs, result.rig.where)


def judge_logs(result: Calibration, log_paths: Sequence[Path]) -> tuple[Judged, ...]:
    """Each log judged with its own rig and with the calibrated one."""
    text = calibrated_text(result)
    where = f"calibrated from {result.rig.where}"
    return tuple(j for path in log_paths for j in judge_with_rig(path, text, where))


def judged_json(judged: Sequence[Judged]) -> list[dict[str, Any]]:
    """``judged`` entries of the JSON: each log's configurations, before and after."""
    return [dataclasses.asdict(j) for j in judged]


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def to_json(result: Calibration) -> dict[str, Any]:
    """The contract: schema_version, samples, logs, parameters (value, ci95, unit, u),
    residual_rms_n, correlation, identifiable, holdout."""
    found = result.fit
    names = [p.name for p in found.free]
    return {
        "schema_version": SCHEMA_VERSION,
        "samples": len(result.samples),
        "logs": [{"path": log.path, "sha256": log.sha256} for log in result.samples.logs],
        "parameters": {
            p.name: {
                "value": float(v),
                "ci95": [float(lo), float(hi)],
                "unit": p.unit,
                "u": float(u),
                "rig": result.rig.values.get(p),
            }
            for p, v, (lo, hi), u in zip(found.free, found.theta, found.ci95, found.u, strict=True)
        },
        "residual_rms_n": found.residual_rms_n,
        "correlation": {
            a: {b: _number(found.correlation[i, j]) for j, b in enumerate(names)}
            for i, a in enumerate(names)
        },
        "identifiable": found.identifiability.identifiable,
        "condition_number": found.identifiability.condition,
        "loss": found.loss,
        "holdout": [
            {
                "configuration": h.configuration,
                "samples": h.samples,
                "measured_n": h.measured_n,
                "predicted_n": h.predicted_n,
                "en": h.en,
                "U_measured_n": 2.0 * h.u_measured_n,
                "U_predicted_n": 2.0 * h.u_predicted_n,
                "predicted_rig_n": h.predicted_rig_n,
                "en_rig": h.en_rig,
            }
            for h in result.holdouts
        ],
    }

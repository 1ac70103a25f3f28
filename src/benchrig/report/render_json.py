"""The machine-readable report: ``report.json`` with ``schema_version`` and ``outcome``.

Floats are rounded to 6 decimals (µN, µrad) so the file reads well and stays stable; every
missing value is ``null`` (the file never holds NaN or Infinity).
"""

from __future__ import annotations

import json
import math
from typing import Any

from benchrig import __version__
from benchrig.model import Measured, Propagated
from benchrig.plan import StanceInfo
from benchrig.report.checks import Check
from benchrig.report.results import (
    SCHEMA_VERSION,
    Comparison,
    ConfigurationResult,
    Ordering,
    RatioRow,
    RepeatResult,
    Report,
    RunReport,
    Trend,
)
from benchrig.report.stats import Ratio, Summary
from benchrig.report.supply import TorqueBound
from benchrig.report.text import iso_utc
from benchrig.report.verdict import Verdict

DECIMALS = 6


def _num(value: float | None) -> float | None:
    if value is None:
        return None
    number = float(value)
    if not math.isfinite(number):
        return None
    return round(number, DECIMALS) + 0.0  # + 0.0 turns -0.0 into 0.0


def _summary(summary: Summary) -> dict[str, Any]:
    return {
        "n": summary.n,
        "mean_n": _num(summary.mean),
        "sd_n": _num(summary.sd),
        "sem_n": _num(summary.sem),
        "t_975": _num(summary.t),
        "ci95_low_n": _num(summary.ci_low),
        "ci95_high_n": _num(summary.ci_high),
    }


def _ratio(value: Ratio) -> dict[str, Any]:
    return {"value": _num(value.value), "uncertainty": _num(value.uncertainty)}


def _uncertainty(found: Propagated | Measured | None) -> dict[str, Any] | None:
    """u, U = k u, k and the budget (largest first); a prediction's method, a measurement's
    degrees of freedom."""
    if found is None:
        return None
    data: dict[str, Any] = {"u_n": _num(found.u_n), "U_n": _num(found.U_n), "k": _num(found.k)}
    if isinstance(found, Propagated):
        data["method"] = found.method
    else:
        data["dof"] = _num(found.dof)
    data["contributions"] = {name: _num(u) for name, u in found.contributions.items()}
    return data


def _other_end(comparison: Comparison, stance: StanceInfo | None) -> dict[str, Any] | None:
    found = comparison.other_end
    if found is None or stance is None:
        return None
    return {
        "foot_m": [_num(stance.x_end_m), _num(stance.y_m)],
        "predicted_scale_n": _num(found.value_n),
        "u_n": _num(found.u_n),
        "U_n": _num(found.U_n),
    }


def _stance(stance: StanceInfo | None) -> dict[str, Any] | None:
    if stance is None:
        return None
    return {k: _num(v) if isinstance(v, float) else v for k, v in stance.model_dump().items()}


def _torque_bound(bound: TorqueBound | None) -> dict[str, Any] | None:
    if bound is None:
        return None
    return {
        "bound_by": bound.bound_by,
        "commanded_current_a": {k: _num(v) for k, v in bound.commanded_current_a.items()},
        "reported_current_a": {k: _num(v) for k, v in bound.reported_current_a.items()},
        "supply_current_a": _num(bound.supply_current_a),
        "supply_limit_a": _num(bound.supply_limit_a),
        "text": bound.text(),
    }


def _repeat(repeat: RepeatResult) -> dict[str, Any]:
    return {
        "repeat": repeat.repeat,
        "complete": repeat.complete,
        "samples_n": [_num(v) for v in repeat.samples_n],
        "measured_n": _num(repeat.measured_n),
        "predicted_scale_n": _num(repeat.predicted_scale_n),
        "predicted_fx_n": _num(repeat.predicted_fx_n),
        "predicted_fy_n": _num(repeat.predicted_fy_n),
        "model_only_scale_n": _num(repeat.model_only_scale_n),
        "model_only_fx_n": _num(repeat.model_only_fx_n),
        "live_prediction_scale_n": _num(repeat.live_scale_n),
        "motor_states": repeat.motor_states,
        "readings_missing": repeat.readings_missing,
        "q_rad": None if repeat.q_rad is None else {k: _num(v) for k, v in repeat.q_rad.items()},
        "torque_bound": _torque_bound(repeat.torque_bound),
        "windows": [
            {
                "step_index": w.step_index,
                "start_ns": w.start_ns,
                "end_ns": w.end_ns,
                "duration_s": _num((w.end_ns - w.start_ns) / 1e9),
                "sample_times_ns": list(w.sample_times_ns),
            }
            for w in repeat.windows
        ],
    }


def _check(check: Check) -> dict[str, Any]:
    """One judged expectation: the contract's six fields, then how its limit applies."""
    return {
        "name": check.name,
        "verdict": check.verdict.value,
        "measured": _num(check.measured),
        "limit": _num(check.limit),
        "unit": check.unit,
        "detail": check.detail,
        "bound": check.bound,
    }


def _configuration(config: ConfigurationResult) -> dict[str, Any]:
    tol = config.tolerance
    prediction = config.predicted.mean
    pose = config.pose
    return {
        "name": config.name,
        "leg": config.leg,
        "preset": config.preset,
        "lengths_m": {k: _num(v) for k, v in config.lengths.as_dict().items()},
        "verdict": config.verdict.value,
        "reason": config.reason,
        "expectation": config.expectation,
        "finding": config.finding,
        "tolerance": {
            "abs_n": _num(tol.abs_n),
            "rel": _num(tol.rel),
            "marginal_band": _num(tol.marginal_band),
            "limit_n": _num(config.limit_n),
            "marginal_from_n": _num(tol.marginal_from_n(prediction))
            if prediction is not None
            else None,
        },
        "criterion": config.criterion,
        "measured": _summary(config.measured),
        "predicted": {**_summary(config.predicted), "fx_n": _num(config.predicted_fx_n)},
        "prediction_uncertainty": _uncertainty(config.comparison.prediction),
        "measurement_uncertainty": _uncertainty(config.comparison.measurement),
        "en": _num(config.comparison.en),
        "other_end": _other_end(config.comparison, pose.stance if pose else None),
        "model_only_scale_n": _num(config.model_only_n),
        "live_prediction_scale_n": _num(config.live_n),
        "difference_n": _num(config.difference_n),
        "relative_error": _num(config.relative_error),
        "published": None
        if config.published_force_n is None
        else {
            "force_n": _num(config.published_force_n),
            "uncertainty_n": _num(config.published_uncertainty_n),
        },
        "planned_repeats": config.planned_repeats,
        "readings_missing": sum(r.readings_missing for r in config.repeats),
        "start_ns": config.start_ns,
        "duration_s": _num(config.duration_s),
        "pose": None
        if pose is None
        else {
            "foot_m": [_num(pose.foot_m[0]), _num(pose.foot_m[1])],
            "mode": pose.mode,
            "branch": pose.branch,
            "q_rad": {k: _num(v) for k, v in pose.q_rad.items()},
            "condition_number": _num(pose.condition_number),
            "max_fx_per_nm": _num(pose.max_fx_per_nm),
            "sensitivity_per_mm": _num(pose.sensitivity_per_mm),
            "stance": _stance(pose.stance),
        },
        "cross_check": {
            "samples": config.cross_check.samples,
            "max_abs_difference_n": _num(config.cross_check.max_abs_difference_n),
            "limit_n": _num(config.cross_check.limit_n),
            "agrees": config.cross_check.agrees,
        },
        "repeats": [_repeat(r) for r in config.repeats],
        "checks": [_check(c) for c in config.checks],
    }


def _ratio_row(row: RatioRow) -> dict[str, Any]:
    return {
        "configuration": row.configuration,
        "measured": _ratio(row.measured),
        "predicted": _ratio(row.predicted),
        "model_only": _ratio(row.model_only),
        "published": _ratio(row.published),
        "published_force_n": _num(row.published_force_n),
        "published_uncertainty_n": _num(row.published_uncertainty_n),
        "predicted_other_end": _ratio(row.predicted_other_end),
    }


def _ordering(order: Ordering | None) -> dict[str, Any] | None:
    if order is None:
        return None
    data: dict[str, Any] = {"published": list(order.published)} if order.published else {}
    data.update(
        {
            "predicted": list(order.predicted),
            "measured": list(order.measured),
            "reproduced_by_prediction": order.reproduced_by_prediction,
            "reproduced_by_measurement": order.reproduced_by_measurement,
            "predicted_other_end": list(order.predicted_other_end),
            "reproduced_at_other_end": order.reproduced_at_other_end,
            "words": order.words,
        }
    )
    return data


def _rig_calibration(run: RunReport) -> dict[str, Any] | None:
    """The calibrated rig's SHA-256 and the logs it was fitted from (None: not calibrated)."""
    found = run.rig_calibration
    if found is None:
        return None
    return {
        "rig_sha256": found.rig_sha256,
        "stamp": found.stamp,
        "fitted_from": [{"sha256": sha, "path": path} for sha, path in found.fitted_from],
    }


def _run(run: RunReport) -> dict[str, Any]:
    return {
        "label": run.label,
        "log": {"name": run.log_name, "sha256": run.sha256, "bytes": run.size_bytes},
        "protocol": run.protocol,
        "rig": run.rig,
        "simulated": run.simulated,
        "rehearsal": run.rehearsal,
        "software_version": run.software_version,
        "git_describe": run.git_describe,
        "started_ns": run.start_ns,
        "started_utc": iso_utc(run.start_ns) if run.start_ns is not None else None,
        "ended_ns": run.end_ns,
        "duration_s": _num(run.duration_s),
        "run_outcome": run.run_outcome,
        "run_reason": run.run_reason,
        "outcome": run.outcome.value,
        "baseline": run.baseline,
        "marginal_band": _num(run.marginal_band),
        "scale_sign": run.scale_sign,
        "counts": {v.value: run.count(v) for v in Verdict},
        "configurations": [_configuration(c) for c in run.configurations],
        "ratios": [_ratio_row(r) for r in run.ratios],
        "ordering": _ordering(run.ordering),
        "uncertainty_budget": list(run.budget),
        "rig_calibration": _rig_calibration(run),
        "integrity": list(run.integrity),
        "warnings": list(run.warnings),
    }


def _trend(trend: Trend) -> dict[str, Any]:
    return {
        "protocol": trend.protocol,
        "runs": list(trend.run_labels),
        "configurations": [
            {
                "name": name,
                "points": [
                    {
                        "run": p.run_label,
                        "started_ns": p.start_ns,
                        "verdict": p.verdict.value,
                        "measured_n": _num(p.measured_n),
                        "ci95_half_width_n": _num(p.half_width_n),
                        "predicted_n": _num(p.predicted_n),
                        "relative_error": _num(p.relative_error),
                    }
                    for p in points
                ],
            }
            for name, points in trend.series
        ],
    }


def to_json_dict(report: Report) -> dict[str, Any]:
    """The report as plain JSON data (the content of ``report.json``)."""
    return {
        "schema_version": SCHEMA_VERSION,
        "generator": {"name": "benchrig.report", "version": __version__},
        "outcome": report.outcome.value,
        "exit_code": report.exit_code,
        "counts": {v.value: sum(run.count(v) for run in report.runs) for v in Verdict},
        "runs": [_run(run) for run in report.runs],
        "trends": [_trend(t) for t in report.trends],
    }


def render_json(report: Report) -> bytes:
    """``report.json``: UTF-8, two-space indent, a final newline."""
    text = json.dumps(to_json_dict(report), indent=2, ensure_ascii=False, allow_nan=False)
    return (text + "\n").encode("utf-8")

"""Calibrate the bench from its own runs: the torque constant, joint friction and calibration
offsets fitted to every kept scale sample of the logs, with 95 % intervals, correlations, an
identifiability check, holdout E_n, the calibrated rig file and plots (issue 14).

Rooms inside: ``samples`` (gather from logs), ``parameters`` (names, values), ``residuals`` (the
model at the reported states), ``fit`` (least squares, covariance), ``identifiability``,
``holdout``, ``rig_writer`` (ruamel.yaml round trip), ``plots``, ``api`` (one calibration, JSON).
"""

from __future__ import annotations

from pathlib import Path

from benchrig.calibrate.api import (
    Calibration,
    RigSource,
    calibrate,
    calibrated_text,
    judge_logs,
    judged_json,
    to_json,
)
from benchrig.calibrate.fit import LOSSES, Fit, fit
from benchrig.calibrate.holdout import Holdout, holdout
from benchrig.calibrate.identifiability import UnidentifiableError
from benchrig.calibrate.judge import Judged, judge_with_rig
from benchrig.calibrate.parameters import BenchValues, FitRequest, Parameter, parameters
from benchrig.calibrate.plots import write_plots
from benchrig.calibrate.rig_writer import write_rig
from benchrig.calibrate.samples import SampleGroup, SampleSet, gather


def write_rig_file(out: Path, result: Calibration) -> str:
    """Write ``result``'s calibrated rig (its rig file with the fitted values) to ``out``."""
    return write_rig(out, calibrated_text(result), result.rig.where)


__all__ = [
    "LOSSES",
    "BenchValues",
    "Calibration",
    "Fit",
    "FitRequest",
    "Holdout",
    "Judged",
    "Parameter",
    "RigSource",
    "SampleGroup",
    "SampleSet",
    "UnidentifiableError",
    "calibrate",
    "calibrated_text",
    "fit",
    "gather",
    "holdout",
    "judge_logs",
    "judge_with_rig",
    "judged_json",
    "parameters",
    "to_json",
    "write_plots",
    "write_rig",
    "write_rig_file",
]

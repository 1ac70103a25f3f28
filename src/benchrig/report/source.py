"""Everything a report needs, read from one run log (the log is the only source of truth).

``read_run(path)`` opens the MCAP and returns the plan as it was attached (``plan.json``), the
model parameters from the ``model`` metadata record (falling back to the plan), the step
events, the run's lifecycle and the tables the analysis reads. Nothing in-memory from the run.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from benchrig.errors import LogError
from benchrig.model import LinkLengths
from benchrig.record import BenchLog, open_log, schemas

MOTORS: tuple[str, str] = ("A", "D")
PLAN_ATTACHMENT = "plan.json"


@dataclass(frozen=True)
class Calibration:
    """q_link = offset_rad + direction * motor_position_rad (docs/architecture.md)."""

    offset_rad: float
    direction: float

    def link_angle(self, motor_position_rad: np.ndarray) -> np.ndarray:
        """Link angles (rad) of motor positions (rad)."""
        return self.offset_rad + self.direction * motor_position_rad


@dataclass(frozen=True)
class RigModel:
    """The model parameters of the run: torque constants, calibration and the scale's axis."""

    torque_constant_nm_per_a: dict[str, float]
    calibration: dict[str, Calibration]
    scale_sign: int


@dataclass(frozen=True)
class ConfigurationPlan:
    """One planned configuration with how it is judged (from ``plan.json``)."""

    name: str
    preset: str
    lengths: LinkLengths
    tolerance_abs_n: float
    tolerance_rel: float
    published_force_n: float | None
    published_uncertainty_n: float | None


@dataclass(frozen=True)
class StepPlan:
    """One planned step (from ``plan.json``)."""

    index: int
    kind: str
    label: str
    configuration: str
    repeat: int | None
    params: dict[str, Any]


@dataclass(frozen=True)
class StepEvents:
    """When a step started and ended in the log (None: not in the log) and whether it went well."""

    index: int
    start_ns: int | None
    end_ns: int | None
    ok: bool | None
    detail: str


@dataclass(frozen=True)
class Lifecycle:
    """How the run ended, from ``/run/lifecycle`` (``outcome`` None: the log has no end)."""

    started_ns: int | None
    ended_ns: int | None
    outcome: str | None
    reason: str | None


@dataclass
class RunSource:
    """One log, read: plan, model parameters, events and the tables of the analysis."""

    path: Path
    sha256: str
    size_bytes: int
    log: BenchLog
    protocol: str
    rig: str
    simulated: bool
    software_version: str
    git_describe: str
    marginal_band: float
    model: RigModel
    configurations: list[ConfigurationPlan]
    steps: list[StepPlan]
    events: dict[int, StepEvents]
    lifecycle: Lifecycle
    integrity: list[str] = field(default_factory=list)

    def table(self, topic: str) -> pd.DataFrame | None:
        """The DataFrame of a topic, or None if the log has no such topic."""
        if topic not in self.log.channels:
            return None
        return self.log.table(topic)

    @property
    def start_ns(self) -> int | None:
        """The run's start: the ``started`` lifecycle event, else the first message."""
        return self.lifecycle.started_ns if self.lifecycle.started_ns else self.log.start_ns

    @property
    def end_ns(self) -> int | None:
        """The run's end: the ``ended`` lifecycle event, else the last message in the log."""
        return self.lifecycle.ended_ns if self.lifecycle.ended_ns else self.log.end_ns


def _sha256(path: Path) -> tuple[str, int]:
    digest = hashlib.sha256()
    size = 0
    with path.open("rb") as handle:
        while chunk := handle.read(1 << 20):
            digest.update(chunk)
            size += len(chunk)
    return digest.hexdigest(), size


def _json_field(record: dict[str, str], key: str) -> Any:
    try:
        return json.loads(record[key])
    except (KeyError, ValueError):
        return None


def _plan(log: BenchLog) -> dict[str, Any]:
    attachment = log.attachments.get(PLAN_ATTACHMENT)
    if attachment is None:
        raise LogError(
            f"{log.path}: not a benchrig run log: it has no {PLAN_ATTACHMENT} attachment "
            f"(attachments: {', '.join(sorted(log.attachments)) or 'none'})"
        )
    try:
        plan = json.loads(attachment.data)
    except ValueError as err:
        raise LogError(f"{log.path}: {PLAN_ATTACHMENT} is not JSON ({err})") from err
    if not isinstance(plan, dict) or not isinstance(plan.get("configurations"), list):
        raise LogError(f"{log.path}: {PLAN_ATTACHMENT} is not a benchrig plan")
    return plan


def _optional_float(value: Any) -> float | None:
    if value is None:
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def _rig_model(log: BenchLog, plan: dict[str, Any]) -> RigModel:
    """Model parameters from the ``model`` metadata record, each falling back to the plan."""
    record = log.metadata.get("model", {})
    kt: Any = _json_field(record, "torque_constant_nm_per_a") or plan.get(
        "torque_constant_nm_per_a"
    )
    cal: Any = _json_field(record, "calibration") or plan.get("calibration")
    sign: Any = record.get("scale_sign", plan.get("scale_sign"))
    try:
        return RigModel(
            torque_constant_nm_per_a={m: float(kt[m]) for m in MOTORS},
            calibration={
                m: Calibration(float(cal[m]["offset_rad"]), float(cal[m]["direction"]))
                for m in MOTORS
            },
            scale_sign=1 if int(float(sign)) >= 0 else -1,
        )
    except (KeyError, TypeError, ValueError) as err:
        raise LogError(
            f"{log.path}: the log lacks the model parameters (torque constants, calibration, "
            f"scale sign) in its 'model' metadata and its plan: {err!r}"
        ) from err


def _configurations(log: BenchLog, plan: dict[str, Any]) -> list[ConfigurationPlan]:
    logged = _json_field(log.metadata.get("model", {}), "configurations") or {}
    out: list[ConfigurationPlan] = []
    try:
        for config in plan["configurations"]:
            name = str(config["name"])
            lengths = logged.get(name) or config["lengths"]
            out.append(
                ConfigurationPlan(
                    name=name,
                    preset=str(config.get("preset", "")),
                    lengths=LinkLengths(**{k: float(v) for k, v in lengths.items()}),
                    tolerance_abs_n=float(config["tolerance_abs_n"]),
                    tolerance_rel=float(config["tolerance_rel"]),
                    published_force_n=_optional_float(config.get("published_force_n")),
                    published_uncertainty_n=_optional_float(config.get("published_uncertainty_n")),
                )
            )
    except (KeyError, TypeError, ValueError) as err:
        raise LogError(
            f"{log.path}: {PLAN_ATTACHMENT} has a malformed configuration: {err!r}"
        ) from err
    return out


def _steps(log: BenchLog, plan: dict[str, Any]) -> list[StepPlan]:
    try:
        return [
            StepPlan(
                index=int(step["index"]),
                kind=str(step["kind"]),
                label=str(step.get("label", "")),
                configuration=str(step["configuration"]),
                repeat=None if step.get("repeat") is None else int(step["repeat"]),
                params=dict(step.get("params") or {}),
            )
            for step in plan.get("steps", [])
        ]
    except (KeyError, TypeError, ValueError) as err:
        raise LogError(f"{log.path}: {PLAN_ATTACHMENT} has a malformed step: {err!r}") from err


def _events(log: BenchLog) -> dict[int, StepEvents]:
    if schemas.PROTOCOL_STEP not in log.channels:
        return {}
    frame = log.table(schemas.PROTOCOL_STEP)
    if frame.empty:
        return {}
    starts: dict[int, int] = {}
    ends: dict[int, tuple[int, bool | None, str]] = {}
    times = frame["log_time_ns"].to_numpy(dtype=np.int64)
    kinds = frame["event"].astype(object).to_numpy()
    indices = frame["index"].to_numpy(dtype=np.int64)
    oks = frame["ok"].astype(object).to_numpy() if "ok" in frame else [None] * len(frame)
    details = frame["detail"].astype(object).to_numpy() if "detail" in frame else [""] * len(frame)
    for t, kind, index, ok, detail in zip(times, kinds, indices, oks, details, strict=True):
        i = int(index)
        if kind == "start":
            starts.setdefault(i, int(t))
        elif kind == "end" and i not in ends:
            flag = None if ok is None or ok is pd.NA else bool(ok)
            text = "" if detail is None or detail is pd.NA else str(detail)
            ends[i] = (int(t), flag, text)
    out: dict[int, StepEvents] = {}
    for i in sorted(set(starts) | set(ends)):
        end = ends.get(i)
        out[i] = StepEvents(
            i,
            starts.get(i),
            end[0] if end else None,
            end[1] if end else None,
            end[2] if end else "",
        )
    return out


def _text(value: Any) -> str | None:
    if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
        return None
    return str(value)


def _lifecycle(log: BenchLog) -> Lifecycle:
    if schemas.RUN_LIFECYCLE not in log.channels:
        return Lifecycle(None, None, None, None)
    started = ended = None
    outcome = reason = None
    for message, t in zip(
        log.messages(schemas.RUN_LIFECYCLE),
        log.table(schemas.RUN_LIFECYCLE)["log_time_ns"].tolist(),
        strict=True,
    ):
        if message.get("event") == "started" and started is None:
            started = int(t)
        elif message.get("event") == "ended":
            ended, outcome, reason = (
                int(t),
                _text(message.get("outcome")),
                _text(message.get("reason")),
            )
    return Lifecycle(started, ended, outcome, reason)


def read_run(path: str | Path) -> RunSource:
    """Open one run log for reporting; ``LogError`` (exit 2) if it is not a readable run log."""
    target = Path(path)
    log = open_log(target)
    sha, size = _sha256(target)
    plan = _plan(log)
    info = log.metadata.get("benchrig", {})
    lifecycle = _lifecycle(log)
    try:
        band = float(plan.get("marginal_band", 0.2))
    except (TypeError, ValueError) as err:
        raise LogError(f"{target}: {PLAN_ATTACHMENT} has a malformed marginal_band") from err
    return RunSource(
        path=target,
        sha256=sha,
        size_bytes=size,
        log=log,
        protocol=str(plan.get("protocol") or info.get("protocol_name") or "?"),
        rig=str(plan.get("rig") or info.get("rig_name") or "?"),
        simulated=bool(plan.get("simulated", info.get("simulated") == "true")),
        software_version=info.get("version", ""),
        git_describe=info.get("git_describe", ""),
        marginal_band=band,
        model=_rig_model(log, plan),
        configurations=_configurations(log, plan),
        steps=_steps(log, plan),
        events=_events(log),
        lifecycle=lifecycle,
        integrity=log.integrity.describe(),
    )

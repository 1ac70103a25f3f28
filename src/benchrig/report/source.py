"""Everything a report needs, read from one run log (the log is the only source of truth).

``read_run(path)`` opens the MCAP and returns the plan as it was attached (``plan.json``, read by
``benchrig.plan.read_plan``: its configurations, steps, torque constants and calibration), the
step events, the run's lifecycle and the tables the analysis reads. Nothing in-memory from the run.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

from benchrig.errors import LogError
from benchrig.model import MotorModel
from benchrig.plan import PLAN_ATTACHMENT, Plan, PlannedConfiguration, PlanStep, read_plan
from benchrig.record import BenchLog, open_log, schemas
from benchrig.record.columns import Columns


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
    """One log, read: the plan it ran, its events and the tables of the analysis."""

    path: Path
    sha256: str
    size_bytes: int
    log: BenchLog
    plan: Plan
    software_version: str
    git_describe: str
    events: dict[int, StepEvents]
    lifecycle: Lifecycle
    integrity: list[str] = field(default_factory=list)

    @property
    def protocol(self) -> str:
        """The protocol's name."""
        return self.plan.protocol

    @property
    def rig(self) -> str:
        """The rig's name."""
        return self.plan.rig

    @property
    def simulated(self) -> bool:
        """True for a run on the simulated rig."""
        return self.plan.simulated

    @property
    def rehearsal(self) -> bool:
        """True for a rehearsal: a person answered the prompts of the simulated rig."""
        return self.log.metadata.get("benchrig", {}).get("rehearsal") == "true"

    @property
    def marginal_band(self) -> float:
        """The protocol's marginal band (fraction of the tolerance)."""
        return self.plan.marginal_band

    @property
    def scale_sign(self) -> int:
        """The sign of F_x that tensions the scale's cable."""
        return self.plan.scale_sign

    @property
    def motors(self) -> dict[str, MotorModel]:
        """Calibration and torque constant of every motor, as the run used them."""
        return self.plan.motors

    @property
    def configurations(self) -> list[PlannedConfiguration]:
        """The planned configurations, in order."""
        return self.plan.configurations

    @property
    def steps(self) -> list[PlanStep]:
        """The planned steps, in order."""
        return self.plan.steps

    def table(self, topic: str) -> Columns | None:
        """The columns of a topic, or None if the log has no such topic."""
        if topic not in self.log.channels:
            return None
        return self.log.columns(topic)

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


def _plan(log: BenchLog) -> Plan:
    attachment = log.attachments.get(PLAN_ATTACHMENT)
    if attachment is None:
        raise LogError(
            f"{log.path}: not a benchrig run log: it has no {PLAN_ATTACHMENT} attachment "
            f"(attachments: {', '.join(sorted(log.attachments)) or 'none'})"
        )
    return read_plan(attachment.data, str(log.path))


def _flag(value: object) -> bool | None:
    return None if value is None else bool(value)


def _text(value: object) -> str | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return str(value)


def _events(log: BenchLog) -> dict[int, StepEvents]:
    """The first start and the first end of every step index in ``/protocol/step``."""
    if schemas.PROTOCOL_STEP not in log.channels:
        return {}
    frame = log.columns(schemas.PROTOCOL_STEP)
    if frame.empty:
        return {}
    starts: dict[int, int] = {}
    ends: dict[int, tuple[int | None, bool | None, str]] = {}
    rows = zip(
        frame.log_time_ns.tolist(),
        frame.objects("event"),
        frame.ints("index").tolist(),
        frame.objects("ok"),
        frame.objects("detail", ""),
        strict=True,
    )
    for t, kind, index, ok, detail in rows:
        if kind == "start":
            starts.setdefault(index, t)
        elif kind == "end" and index not in ends:
            ends[index] = (t, _flag(ok), "" if detail is None else str(detail))
    return {
        i: StepEvents(i, starts.get(i), *ends.get(i, (None, None, "")))
        for i in sorted(set(starts) | set(ends))
    }


def _lifecycle(log: BenchLog) -> Lifecycle:
    if schemas.RUN_LIFECYCLE not in log.channels:
        return Lifecycle(None, None, None, None)
    started = ended = None
    outcome = reason = None
    for message, t in zip(
        log.messages(schemas.RUN_LIFECYCLE),
        log.columns(schemas.RUN_LIFECYCLE).log_time_ns.tolist(),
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
    info = log.metadata.get("benchrig", {})
    return RunSource(
        path=target,
        sha256=sha,
        size_bytes=size,
        log=log,
        plan=_plan(log),
        software_version=info.get("version", ""),
        git_describe=info.get("git_describe", ""),
        events=_events(log),
        lifecycle=_lifecycle(log),
        integrity=log.integrity.describe(),
    )

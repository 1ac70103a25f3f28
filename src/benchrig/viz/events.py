"""Protocol and event rows of the run views: step, repeat and prompt lanes, foot targets and
stances, force-arrow clears, and the words of the log lines (used by ``Translator``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import rerun as rr

from benchrig.viz import paths
from benchrig.viz.columns import Columns
from benchrig.viz.context import StepTarget
from benchrig.viz.send import send_row, send_states, time_column


def merged_events(steps: Columns | None, prompts: Columns | None) -> list[tuple[int, int, int]]:
    """(time, 0 step | 1 prompt, row) of both topics, in time order (steps first at a tie)."""
    events: list[tuple[int, int, int]] = []
    if steps is not None:
        events += [(t, 0, row) for row, t in enumerate(steps.times_ns.tolist())]
    if prompts is not None:
        events += [(t, 1, row) for row, t in enumerate(prompts.times_ns.tolist())]
    return sorted(events)


def error_text(motor: str, code: int, name: str | None) -> tuple[str, str]:
    """The log level and line of a motor's error code changing to ``code`` (0: cleared)."""
    if code:
        return "WARN", f"motor {motor}: error {name or '?'} (code {code})"
    return "INFO", f"motor {motor}: error cleared"


def started_text(protocol: str | None, rig: str | None, simulated: bool | None) -> str:
    where = "simulated rig" if simulated else "rig"
    return f"run started: {protocol or '?'} on {where} {rig or '?'}"


def ended_text(outcome: str | None, reason: str | None) -> tuple[str, str]:
    """The log level and line of a run's end."""
    level = {"completed": "INFO", "interrupted": "WARN"}.get(outcome or "", "ERROR")
    return level, f"run {outcome or 'ended'}: {reason or ''}".rstrip(": ")


@dataclass
class ProtocolRows:
    """What the protocol events of one batch send: state lanes, foot targets (None: cleared,
    with the stance), stances, and the times the force arrows are cleared."""

    lanes: dict[str, tuple[list[int], list[str]]] = field(
        default_factory=lambda: {
            paths.STEP_LANE: ([], []),
            paths.REPEAT_LANE: ([], []),
            paths.PROMPT_LANE: ([], []),
        }
    )
    targets: list[tuple[int, tuple[float, float] | None]] = field(default_factory=list)
    stances: list[tuple[int, tuple[float, float], tuple[float, float]]] = field(
        default_factory=list
    )
    clear_forces: list[int] = field(default_factory=list)

    def target(self, time_ns: int, target: StepTarget) -> None:
        """A step's foot target (and its stance, for a walk) from ``time_ns`` on."""
        self.targets.append((time_ns, target.foot_m))
        if target.stance_end_m is not None:
            self.stances.append((time_ns, target.foot_m, target.stance_end_m))

    def lane(self, entity: str, time_ns: int, state: str) -> None:
        """A state of a lane from ``time_ns`` on ("" ends it)."""
        self.lanes[entity][0].append(time_ns)
        self.lanes[entity][1].append(state)

    def send(self, rec: rr.RecordingStream) -> int:
        """Send everything; returns the lane rows sent."""
        sent = sum(send_states(rec, entity, t, v) for entity, (t, v) in self.lanes.items())
        self._send_targets(rec)
        for time_ns, start, end in self.stances:
            send_row(rec, paths.STANCE, time_ns, rr.LineStrips2D([[start, end]]))
        self._send_clears(rec)
        return sent

    def _send_targets(self, rec: rr.RecordingStream) -> None:
        """A target, or an empty row that clears it (and the stance)."""
        if not self.targets:
            return
        rec.send_columns(
            paths.FOOT_TARGET,
            indexes=[time_column([t for t, _ in self.targets])],
            columns=rr.Points2D.columns(
                positions=np.array([p for _, p in self.targets if p is not None]).reshape(-1, 2)
            ).partition([0 if p is None else 1 for _, p in self.targets]),
        )
        for time_ns, point in self.targets:
            if point is None:
                send_row(rec, paths.STANCE, time_ns, rr.LineStrips2D([]))

    def _send_clears(self, rec: rr.RecordingStream) -> None:
        if not self.clear_forces:
            return
        empty = np.empty((0, 2))
        for entity in (paths.FORCE_PREDICTED, paths.FORCE_MEASURED):
            rec.send_columns(
                entity,
                indexes=[time_column(self.clear_forces)],
                columns=rr.Arrows2D.columns(vectors=empty).partition([0] * len(self.clear_forces)),
            )


class StepFields:
    """The fields of ``/protocol/step`` used above, read once per batch."""

    def __init__(self, columns: Columns) -> None:
        self.event = columns.text("event")
        index = columns.num("index")
        self.index: list[int | None] = [int(v) if math.isfinite(v) else None for v in index]
        self.kind = columns.text("kind")
        self.label = columns.text("label")
        self.repeat = columns.num("repeat").tolist()
        self.ok = columns.flag("ok")
        self.detail = columns.text("detail")


class PromptFields:
    """The fields of ``/protocol/prompt`` used above."""

    def __init__(self, columns: Columns) -> None:
        self.text = columns.text("text")
        self.answer = columns.text("answer")
        self.answered_by = columns.text("answered_by")

"""Gather: every kept scale sample of the logs, with the motor states reported at its time.

A sample is kept where the report keeps it (``benchrig.report.gather``): inside a ``sample_scale``
step that ended well, stable only when the step waited for stable readings. Its motor states are
the latest each motor reported at or before the sample (``benchrig.report.predict.states_at``).
Peak-hold readings are left out: a peak has no one motor state to be compared with.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from benchrig.errors import InputError, LogError
from benchrig.model import LinkLengths, MotorModel
from benchrig.model.kinematics import AssemblyBranch
from benchrig.plan import (
    MOTORS,
    FollowPathStep,
    PlanStep,
    PlanUncertainty,
    PoseStep,
    SampleScaleStep,
)
from benchrig.report.gather import latest_before, read_tables, step_windows, window_samples
from benchrig.report.predict import states_at
from benchrig.report.source import RunSource, read_run

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SampleGroup:
    """The kept samples of one configuration at one assembly branch in one log: the arrays are
    aligned, one entry per scale sample."""

    log: str
    configuration: str
    lengths: LinkLengths
    branch: AssemblyBranch
    position_rad: dict[str, FloatArray]  # reported motor shaft angles A, D
    current_a: dict[str, FloatArray]  # reported phase currents A, D
    measured_n: FloatArray
    repeat: NDArray[np.int64]  # the plan's repeat (-1 outside repeats)

    def __len__(self) -> int:
        return len(self.measured_n)


@dataclass(frozen=True)
class LogInfo:
    """One log as the calibration names it."""

    path: str
    sha256: str
    rig_sha256: str
    rig_text: str | None  # the rig file attached to the log, byte for byte (decoded)


@dataclass(frozen=True)
class SampleSet:
    """Every kept sample of the logs, grouped, with the rig model the logs were run with."""

    groups: tuple[SampleGroup, ...]
    logs: tuple[LogInfo, ...]
    motors: dict[str, MotorModel]
    budget: PlanUncertainty
    scale_sign: int

    def __len__(self) -> int:
        return sum(len(g) for g in self.groups)

    @property
    def configurations(self) -> tuple[str, ...]:
        """The configurations with samples, in the order they first appear."""
        return tuple(dict.fromkeys(g.configuration for g in self.groups))

    def without(self, configuration: str) -> SampleSet:
        """The samples of every other configuration."""
        kept = tuple(g for g in self.groups if g.configuration != configuration)
        return SampleSet(kept, self.logs, self.motors, self.budget, self.scale_sign)

    def only(self, configuration: str) -> SampleSet:
        """The samples of one configuration."""
        kept = tuple(g for g in self.groups if g.configuration == configuration)
        return SampleSet(kept, self.logs, self.motors, self.budget, self.scale_sign)

    def clusters(self, level_step_a: float, pose_step_rad: float) -> NDArray[np.int64]:
        """Which readings share their true value: one id per (group, pose, current level).

        The readings of one pose at one level, in every repeat, are the same force seen through
        the same display step: their rounding errors are alike, not independent."""
        keys: dict[tuple[int, ...], int] = {}
        out = []
        for index, g in enumerate(self.groups):
            rounded = np.stack(
                [np.round(np.abs(g.current_a[m]) / level_step_a) for m in MOTORS]
                + [np.round(g.position_rad[m] / pose_step_rad) for m in MOTORS]
            ).astype(np.int64)
            for column in rounded.T.tolist():
                out.append(keys.setdefault((index, *column), len(keys)))
        return np.asarray(out, dtype=np.int64)

    def measured_n(self) -> FloatArray:
        """Every measured scale force, group after group."""
        if not self.groups:
            return np.empty(0)
        return np.concatenate([g.measured_n for g in self.groups])


def _branch(steps: Sequence[PlanStep], step: SampleScaleStep) -> AssemblyBranch:
    same = [s for s in steps if s.configuration == step.configuration]
    posing = latest_before(same, step.index, (PoseStep, FollowPathStep))
    pose = posing.pose_after() if posing is not None else None
    return pose.branch if pose is not None else "down"


def _log_groups(source: RunSource) -> list[SampleGroup]:
    """The kept samples of one log, one group per configuration and branch."""
    tables = read_tables(source)
    if not tables.has_motors:
        return []
    lengths = {c.name: c.lengths for c in source.configurations}
    parts: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray, int]]] = {}
    for step in source.steps:
        if not isinstance(step, SampleScaleStep) or step.params.peak:
            continue
        found = step_windows(tables, source.steps, source.events, step)
        if found is None:
            continue
        for window in found.windows:
            times, forces = window_samples(
                tables, window.samples_from_ns, window.samples_to_ns, step.params.wait_stable
            )
            if times:
                key = (step.configuration, _branch(source.steps, step))
                repeat = -1 if step.repeat is None else step.repeat
                parts.setdefault(key, []).append((np.asarray(times), np.asarray(forces), repeat))
    groups = []
    for (configuration, branch), found_parts in parts.items():
        at_ns = np.concatenate([t for t, _, _ in found_parts])
        force_n = np.concatenate([f for _, f, _ in found_parts]).astype(np.float64)
        repeats = np.concatenate([np.full(len(t), r, dtype=np.int64) for t, _, r in found_parts])
        states = states_at(tables.motors, at_ns)
        finite = np.isfinite(force_n)
        for m in MOTORS:
            finite &= np.isfinite(states.position_rad[m]) & np.isfinite(states.current_a[m])
        groups.append(
            SampleGroup(
                log=str(source.path),
                configuration=configuration,
                lengths=lengths[configuration],
                branch=branch,  # type: ignore[arg-type]
                position_rad={m: states.position_rad[m][finite] for m in MOTORS},
                current_a={m: states.current_a[m][finite] for m in MOTORS},
                measured_n=force_n[finite],
                repeat=repeats[finite],
            )
        )
    return groups


def _same_rig(first: RunSource, other: RunSource) -> None:
    """Logs fitted together must have read their motors through the same calibration (the
    reported shaft angles are in one frame) and share the scale's axis."""
    for m in MOTORS:
        a, b = first.motors[m].calibration, other.motors[m].calibration
        if a != b:
            raise InputError(
                f"{other.path}: motor {m}'s calibration (offset {b.offset_rad:.6g} rad, direction "
                f"{b.direction:+d}) differs from {first.path}'s ({a.offset_rad:.6g} rad, "
                f"{a.direction:+d}): its shaft angles are in another frame; calibrate the logs "
                "of one mounting together"
            )
    if first.scale_sign != other.scale_sign:
        raise InputError(
            f"{other.path}: scale sign {other.scale_sign:+d} differs from {first.path}'s "
            f"{first.scale_sign:+d}"
        )


def _log_info(source: RunSource) -> LogInfo:
    attachment = source.log.attachments.get("rig.yaml")
    text = attachment.data.decode("utf-8", errors="replace") if attachment is not None else None
    rig_sha = source.log.metadata.get("benchrig", {}).get("rig_sha256", "")
    return LogInfo(str(source.path), source.sha256, rig_sha, text)


def gather(log_paths: Sequence[str | Path]) -> SampleSet:
    """Every kept scale sample of ``log_paths`` (``LogError``/``InputError``, exit 2, for a log
    that cannot be read or that was run with another motor calibration than the first)."""
    if not log_paths:
        raise InputError("no log given: name one or more .mcap run logs")
    sources = [read_run(p) for p in log_paths]
    first = sources[0]
    for other in sources[1:]:
        _same_rig(first, other)
    groups = tuple(g for s in sources for g in _log_groups(s))
    if not groups:
        raise LogError(
            f"{', '.join(str(s.path) for s in sources)}: no kept scale sample with motor states "
            "(no sample_scale step ended well): nothing to calibrate from"
        )
    return SampleSet(
        groups,
        tuple(_log_info(s) for s in sources),
        dict(first.motors),
        first.plan.uncertainty,
        first.scale_sign,
    )

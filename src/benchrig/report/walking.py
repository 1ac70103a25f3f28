"""The walking checks of a configuration, from its walks in the log: the paper's three criteria
for dragging (a flat stance at constant speed, pushing without slipping, torque and joint
velocity of the same sign), tracking of the planned foot path, and the drag force.

- ``tracking_rms``, ``tracking_max``: |foot - planned foot| over the walks (m);
- ``stance_flatness``: RMS of the foot's y_dot over the stance cores (m/s);
- ``stance_speed``: the largest |mean x_dot - commanded| / planned of a stance core (1): the
  foot against the commands as they were streamed (a host stall slows those, and the detail
  says so where it did), in a share of the planned stance speed;
- ``work_alignment.<motor>``: the share of stance-core samples with tau q_dot > 0 (1);
- ``no_slip``: |F_x / F_y| of the predicted foot force over the stance cores (its 99th
  percentile: what the foot held for all but 1 % of the stance time, clear of the quantised
  currents' spikes) against mu, and no slip of the rail inside a stance (1);
- ``drag_force``: the median over the stances of each one's mean scale force over its second
  half, where the slow crane scale has settled (N); every stance's value is in the detail.

A stance core leaves out a tenth at each end (touchdown, lift-off). Checks whose failure more
evidence cannot undo (``tracking_max``, ``no_slip``) FAIL even in a walk the run did not finish;
the others are then ABORTED.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from benchrig.plan import WalkingLimits
from benchrig.report.checks import (
    Bound,
    Check,
    Shown,
    aborted_check,
    measured_check,
    skipped_check,
)
from benchrig.report.verdict import Verdict
from benchrig.report.walk_gather import FloatArray, WalkSeries

#: Checks a walk cut short can still fail (a larger sample cannot make them pass).
FINAL_FAILURES = ("tracking_max", "no_slip")
_MM = Shown(1000.0, "mm", 2)
_MM_S = Shown(1000.0, "mm/s", 1)
_PERCENT = Shown(100.0, "%", 1)
_RATIO = Shown(1.0, "", 3)


@dataclass(frozen=True)
class WalkContext:
    """What the checks need beside the walks: the motors, the band, how the walking went."""

    motors: tuple[str, ...]
    marginal_band: float
    walked: bool  # the configuration has a walk in its plan
    finished: bool  # its steps all ended well
    why_unfinished: str


def _joined(walks: Sequence[WalkSeries], pick: Callable[[WalkSeries], FloatArray]) -> FloatArray:
    parts = [pick(w) for w in walks]
    return np.concatenate(parts) if parts else np.empty(0)


def _stance_rows(walk: WalkSeries) -> np.ndarray:
    return walk.in_stances(walk.time_ns)


def _tracking(walks: Sequence[WalkSeries], limits: WalkingLimits, band: float) -> list[Check]:
    error = _joined(walks, lambda w: np.hypot(*(w.foot_m - w.planned_m).T))
    error = error[np.isfinite(error)]
    out = []
    for name, limit in (
        ("tracking_rms", limits.tracking_rms_m),
        ("tracking_max", limits.tracking_max_m),
    ):
        if limit is None:
            continue
        if not len(error):
            out.append(skipped_check(name, limit, "m", "no motor state during the walk", "max"))
            continue
        rms = name == "tracking_rms"
        what = "RMS foot error" if rms else "largest foot error"
        value = float(np.sqrt(np.mean(error**2))) if rms else float(np.max(error))
        extra = f"{len(error)} motor states over {len(walks)} walk(s)"
        out.append(
            measured_check(name, value, limit, "m", "max", band, what=what, extra=extra, shown=_MM)
        )
    return out


def _flatness(walks: Sequence[WalkSeries], limit: float, band: float) -> Check:
    vy = _joined(walks, lambda w: w.foot_velocity_m_s[_stance_rows(w), 1])
    vy = vy[np.isfinite(vy)]
    if not len(vy):
        return skipped_check("stance_flatness", limit, "m/s", "no stance in the log", "max")
    rms = float(np.sqrt(np.mean(vy**2)))
    extra = f"{len(vy)} stance samples"
    return measured_check(
        "stance_flatness",
        rms,
        limit,
        "m/s",
        "max",
        band,
        what="RMS y_dot",
        extra=extra,
        shown=_MM_S,
    )


def stance_speeds(walk: WalkSeries) -> list[tuple[float, float]]:
    """Each stance core's mean x_dot, of the foot and of the commands as streamed (m/s)."""
    speeds = []
    for stance in walk.stances:
        lo, hi = stance.core_ns
        inside = np.flatnonzero((walk.time_ns >= lo) & (walk.time_ns <= hi))
        if len(inside) < 2:
            continue
        a, b = inside[0], inside[-1]
        dt = (walk.time_ns[b] - walk.time_ns[a]) / 1e9
        foot = (walk.foot_m[b, 0] - walk.foot_m[a, 0]) / dt
        commanded = (walk.planned_m[b, 0] - walk.planned_m[a, 0]) / dt
        speeds.append((float(foot), float(commanded)))
    return speeds


def _speed(walks: Sequence[WalkSeries], limit: float, band: float) -> Check:
    deviations, slowed = [], 0
    for walk in walks:
        planned = abs(walk.stance_velocity_m_s[0])
        for foot, commanded in stance_speeds(walk) if planned else []:
            deviations.append(abs(foot - commanded) / planned)
            slowed += abs(commanded) < (1.0 - 0.5 * limit) * planned
    if not deviations:
        return skipped_check("stance_speed", limit, "1", "no stance in the log", "max")
    extra = f"worst of {len(deviations)} stances against the commanded x_dot"
    if slowed:
        extra += f"; the host streamed {slowed} stance(s) slower than planned (late cycles)"
    return measured_check(
        "stance_speed",
        max(deviations),
        limit,
        "1",
        "max",
        band,
        what="stance mean x_dot off the commanded by",
        extra=extra,
        shown=_PERCENT,
    )


def _alignment(walks: Sequence[WalkSeries], motor: str, limit: float, band: float) -> Check:
    name = f"work_alignment.{motor}"
    power = _joined(walks, lambda w: w.power_w[motor][_stance_rows(w)])
    power = power[np.isfinite(power)]
    if not len(power):
        return skipped_check(name, limit, "1", "no stance in the log", "min")
    share = float(np.mean(power > 0.0))
    extra = f"mean tau q_dot {np.mean(power):+.3f} W over {len(power)} stance samples"
    return measured_check(
        name,
        share,
        limit,
        "1",
        "min",
        band,
        what=f"stance time with tau_{motor} q_dot_{motor} > 0",
        extra=extra,
        shown=_PERCENT,
    )


def _slips_in_stances(walks: Sequence[WalkSeries]) -> int | None:
    total = 0
    for walk in walks:
        if walk.slip_time_ns is None:
            return None
        total += int(walk.in_stances(walk.slip_time_ns, core=False).sum())
    return total


def _no_slip(walks: Sequence[WalkSeries], mu: float, band: float) -> Check:
    grounded = [w for w in walks if w.on_ground]
    if not grounded:
        return skipped_check("no_slip", mu, "1", "the foot walked in the air", "max")
    force = _joined(grounded, lambda w: w.force_n[_stance_rows(w)].ravel()).reshape(-1, 2)
    pressing = np.isfinite(force).all(axis=1) & (force[:, 1] < 0.0)
    if not pressing.any():
        return skipped_check("no_slip", mu, "1", "the foot never pressed in a stance", "max")
    ratio = float(np.percentile(np.abs(force[pressing, 0] / force[pressing, 1]), 99.0))
    slips = _slips_in_stances(grounded)
    check = measured_check(
        "no_slip", ratio, mu, "1", "max", band, what="|F_x/F_y| (99th percentile)", shown=_RATIO
    )
    if slips is None:
        return replace(
            check, detail=check.detail + " (no slip sensor in this log: the ratio alone)"
        )
    if slips:
        return replace(
            check,
            verdict=Verdict.FAIL,
            detail=f"{check.detail.rsplit(':', 1)[0]}: FAIL ({slips} slip(s) of the foot on "
            "the carriage inside the stances)",
        )
    return replace(check, detail=check.detail + " (no slip inside the stances)")


def stance_drag(walk: WalkSeries) -> list[float]:
    """Each stance's mean scale force over its second half (the scale settled)."""
    means = []
    for stance in walk.stances:
        mid = (stance.start_ns + stance.end_ns) // 2
        inside = (walk.scale_time_ns >= mid) & (walk.scale_time_ns <= stance.end_ns)
        if inside.any():
            means.append(float(np.mean(walk.scale_n[inside])))
    return means


def _drag(walks: Sequence[WalkSeries], limit: float, band: float) -> Check:
    grounded = [w for w in walks if w.on_ground]
    if not grounded:
        return skipped_check("drag_force", limit, "N", "the walk dragged nothing", "min")
    means = [m for w in grounded for m in stance_drag(w)]
    if not means:
        return skipped_check("drag_force", limit, "N", "no scale sample in a stance", "min")
    shown = ", ".join(f"{m:.1f}" for m in means)
    return measured_check(
        "drag_force",
        float(np.median(means)),
        limit,
        "N",
        "min",
        band,
        what="median stance drag force",
        extra=f"each stance's settled mean: {shown} N",
    )


def _all(walks: Sequence[WalkSeries], limits: WalkingLimits, ctx: WalkContext) -> list[Check]:
    band = ctx.marginal_band
    checks = _tracking(walks, limits, band)
    if limits.flatness_rms_m_s is not None:
        checks.append(_flatness(walks, limits.flatness_rms_m_s, band))
    if limits.speed_band is not None:
        checks.append(_speed(walks, limits.speed_band, band))
    if limits.alignment_min is not None:
        checks += [_alignment(walks, m, limits.alignment_min, band) for m in ctx.motors]
    if limits.no_slip_mu is not None:
        checks.append(_no_slip(walks, limits.no_slip_mu, band))
    if limits.drag_force_min_n is not None:
        checks.append(_drag(walks, limits.drag_force_min_n, band))
    return checks


def _asked(limits: WalkingLimits, motors: Sequence[str]) -> list[tuple[str, float, str, Bound]]:
    """(name, limit, unit, bound) of every check asked for."""
    rows: list[tuple[str, float | None, str, Bound]] = [
        ("tracking_rms", limits.tracking_rms_m, "m", "max"),
        ("tracking_max", limits.tracking_max_m, "m", "max"),
        ("stance_flatness", limits.flatness_rms_m_s, "m/s", "max"),
        ("stance_speed", limits.speed_band, "1", "max"),
        *((f"work_alignment.{m}", limits.alignment_min, "1", "min") for m in motors),
        ("no_slip", limits.no_slip_mu, "1", "max"),
        ("drag_force", limits.drag_force_min_n, "N", "min"),
    ]
    return [(n, v, u, b) for n, v, u, b in rows if v is not None]


def _unfinished(check: Check, why: str) -> Check:
    """A check of a walk cut short: its FAIL stands where more data cannot undo it."""
    if check.verdict is Verdict.FAIL and check.name in FINAL_FAILURES:
        return replace(check, detail=f"{check.detail}; {why}")
    if check.verdict is Verdict.SKIPPED:
        return check
    return replace(check, verdict=Verdict.ABORTED, detail=f"{check.detail}; ABORTED: {why}")


def walking_checks(
    walks: Sequence[WalkSeries], limits: WalkingLimits | None, ctx: WalkContext
) -> list[Check]:
    """The walking checks the plan asks of a configuration, judged on its walks."""
    if limits is None:
        return []
    if not ctx.walked:
        return [
            skipped_check(name, limit, unit, "the configuration does not walk", bound)
            for name, limit, unit, bound in _asked(limits, ctx.motors)
        ]
    if not walks:
        why = ctx.why_unfinished or "the log holds no walk command"
        make = skipped_check if ctx.finished else aborted_check
        return [
            make(name, limit, unit, why, bound)
            for name, limit, unit, bound in _asked(limits, ctx.motors)
        ]
    checks = _all(walks, limits, ctx)
    if not ctx.finished:
        checks = [_unfinished(c, ctx.why_unfinished) for c in checks]
    return checks

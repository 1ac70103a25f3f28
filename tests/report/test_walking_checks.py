"""The walking checks on walks with known numbers: what each measures, how it is judged against
its limit (PASS, MARGINAL, FAIL, SKIPPED, ABORTED), and its sentence."""

from __future__ import annotations

import numpy as np
import pytest

from benchrig.plan import WalkingLimits
from benchrig.report.checks import judge_bound, worst
from benchrig.report.verdict import Verdict
from benchrig.report.walk_gather import Stance, WalkSeries
from benchrig.report.walking import WalkContext, walking_checks

N = 1001
DT_NS = 2_000_000  # motor states at 500 Hz
SPEED = -0.05  # the planned stance speed, m/s
CTX = WalkContext(("A", "D"), 0.1, walked=True, finished=True, why_unfinished="")


def walk(
    *,
    offset_m: float = 0.001,
    spike_m: float = 0.0,
    speed_share: float = 1.0,
    vy_m_s: float = 0.003,
    power_share: tuple[float, float] = (0.9, 0.5),
    force_n: tuple[float, float] = (-20.0, -40.0),
    slips_at_s: list[float] | None = None,
    scale_n: float = 24.0,
    on_ground: bool = True,
) -> WalkSeries:
    """A two-second walk: one stance over the first second, its numbers given."""
    t = np.arange(N, dtype=np.int64) * DT_NS
    seconds = t / 1e9
    planned = np.stack((SPEED * seconds, np.full(N, -0.15)), axis=-1)
    foot = planned.copy()
    foot[:, 0] = speed_share * SPEED * seconds
    foot[:, 0] += offset_m
    foot[N // 4, 1] += spike_m
    velocity = np.stack((np.full(N, SPEED), vy_m_s * np.where(np.arange(N) % 2, 1, -1)), -1)
    power = {}
    for motor, share in zip(("A", "D"), power_share, strict=True):
        power[motor] = np.where(np.arange(N) % 100 < share * 100, 0.5, -0.5)
    scale_t = np.arange(0, 2_000_000_000, 100_000_000, dtype=np.int64)
    slips = None if slips_at_s is None else np.array([s * 1e9 for s in slips_at_s], np.int64)
    return WalkSeries(
        step_index=1,
        t0_ns=0,
        time_ns=t,
        foot_m=foot,
        planned_m=planned,
        foot_velocity_m_s=velocity,
        force_n=np.tile(np.array(force_n), (N, 1)),
        power_w=power,
        stances=(Stance(0, 1_000_000_000),),
        stance_velocity_m_s=(SPEED, 0.0),
        stance_y_m=-0.15,
        on_ground=on_ground,
        scale_time_ns=scale_t,
        scale_n=np.full(len(scale_t), scale_n),
        slip_time_ns=slips,
    )


ALL = WalkingLimits(
    tracking_rms_m=0.003,
    tracking_max_m=0.006,
    flatness_rms_m_s=0.01,
    speed_band=0.1,
    alignment_min=0.8,
    no_slip_mu=1.0,
    drag_force_min_n=22.24,
)


def by_name(checks):
    return {c.name: c for c in checks}


def test_each_check_measures_what_it_says():
    checks = by_name(walking_checks([walk(spike_m=0.004)], ALL, CTX))
    assert checks["tracking_rms"].measured == pytest.approx(
        np.sqrt((N * 0.001**2 + 0.004**2) / N), rel=1e-6
    )
    assert checks["tracking_max"].measured == pytest.approx(np.hypot(0.001, 0.004))
    assert checks["stance_flatness"].measured == pytest.approx(0.003)
    assert checks["stance_speed"].measured == pytest.approx(0.0, abs=1e-9)
    slow = by_name(walking_checks([walk(speed_share=0.95)], ALL, CTX))
    assert slow["stance_speed"].measured == pytest.approx(0.05)
    assert slow["stance_speed"].verdict is Verdict.PASS
    assert checks["work_alignment.A"].measured == pytest.approx(0.9, abs=0.01)
    assert checks["work_alignment.D"].measured == pytest.approx(0.5, abs=0.01)
    assert checks["no_slip"].measured == pytest.approx(0.5)
    assert checks["drag_force"].measured == pytest.approx(24.0)
    assert checks["work_alignment.D"].verdict is Verdict.FAIL
    assert checks["drag_force"].verdict is Verdict.MARGINAL  # 24 N < 1.1 x 22.24 N (band 10 %)
    assert checks["tracking_rms"].unit == "m" and checks["drag_force"].unit == "N"
    assert checks["tracking_max"].detail.startswith("largest foot error 4.12 mm against <= 6.00 mm")


def test_motor_names_come_from_the_plan():
    ctx = WalkContext(("A", "D"), 0.1, True, True, "")
    names = {c.name for c in walking_checks([walk()], ALL, ctx)}
    assert {"work_alignment.A", "work_alignment.D"} <= names
    left = walk()
    renamed = WalkSeries(**{**left.__dict__, "power_w": {"left.A": left.power_w["A"]}})
    ctx = WalkContext(("left.A",), 0.1, True, True, "")
    (only,) = [c for c in walking_checks([renamed], ALL, ctx) if "alignment" in c.name]
    assert only.name == "work_alignment.left.A"


def test_upper_and_lower_limits_pass_go_marginal_and_fail():
    assert judge_bound(0.5, 1.0, "max", 0.2) is Verdict.PASS
    assert judge_bound(0.9, 1.0, "max", 0.2) is Verdict.MARGINAL
    assert judge_bound(1.01, 1.0, "max", 0.2) is Verdict.FAIL
    assert judge_bound(25.0, 22.24, "min", 0.05) is Verdict.PASS
    assert judge_bound(23.0, 22.24, "min", 0.05) is Verdict.MARGINAL
    assert judge_bound(22.0, 22.24, "min", 0.05) is Verdict.FAIL
    assert judge_bound(float("nan"), 1.0, "max", 0.2) is Verdict.FAIL
    assert worst([Verdict.PASS, Verdict.MARGINAL]) is Verdict.MARGINAL
    assert worst([Verdict.SKIPPED, Verdict.PASS]) is Verdict.PASS
    assert worst([]) is Verdict.SKIPPED


def test_a_slip_inside_a_stance_fails_no_slip_whatever_the_force_ratio():
    limits = WalkingLimits(no_slip_mu=1.0)
    (inside,) = walking_checks([walk(slips_at_s=[0.5])], limits, CTX)
    assert inside.verdict is Verdict.FAIL and inside.measured == pytest.approx(0.5)
    assert "1 slip(s) of the foot on the carriage inside the stances" in inside.detail
    (outside,) = walking_checks([walk(slips_at_s=[1.5])], limits, CTX)  # in the swing
    assert outside.verdict is Verdict.PASS
    (no_sensor,) = walking_checks([walk(slips_at_s=None)], limits, CTX)
    assert "no slip sensor in this log" in no_sensor.detail
    (too_steep,) = walking_checks([walk(force_n=(-45.0, -40.0), slips_at_s=[])], limits, CTX)
    assert too_steep.verdict is Verdict.FAIL and too_steep.measured == pytest.approx(1.125)


def test_an_air_walk_skips_what_needs_the_ground():
    checks = by_name(walking_checks([walk(on_ground=False)], ALL, CTX))
    assert checks["no_slip"].verdict is Verdict.SKIPPED
    assert checks["drag_force"].verdict is Verdict.SKIPPED
    assert "in the air" in checks["no_slip"].detail
    assert checks["tracking_rms"].verdict is Verdict.PASS


def test_a_walk_cut_short_keeps_the_failures_more_data_cannot_undo():
    ctx = WalkContext(("A", "D"), 0.1, True, False, "the run aborted before the walk ended")
    checks = by_name(walking_checks([walk(spike_m=0.01)], ALL, ctx))
    assert checks["tracking_max"].verdict is Verdict.FAIL
    assert "the run aborted" in checks["tracking_max"].detail
    assert checks["tracking_rms"].verdict is Verdict.ABORTED
    assert checks["drag_force"].verdict is Verdict.ABORTED
    assert checks["drag_force"].measured == pytest.approx(24.0)  # what it had reached


def test_checks_asked_of_a_configuration_that_never_walked_are_skipped_or_aborted():
    idle = WalkContext(("A", "D"), 0.1, walked=False, finished=True, why_unfinished="")
    assert {c.verdict for c in walking_checks([], ALL, idle)} == {Verdict.SKIPPED}
    cut = WalkContext(("A", "D"), 0.1, walked=True, finished=False, why_unfinished="it aborted")
    checks = walking_checks([], ALL, cut)
    assert {c.verdict for c in checks} == {Verdict.ABORTED}
    assert len(checks) == 8  # tracking x2, flatness, speed, alignment x2, no slip, drag
    assert walking_checks([walk()], None, CTX) == []

"""Synthetic logs with hand-chosen readings: statistics, verdicts, windows, aborts, ratios."""

from __future__ import annotations

import math

import pytest
from report_synth import OUTSIDE_WINDOW_N, plan_protocol, protocol_text, write_log

from benchrig.report import Outcome, Verdict, build_report

CONFIGS = [("baseline", "baseline"), ("wide", "elongated-N"), ("narrow", "retracted-BC")]
# Offsets of each repeat's two readings from the prediction, N.
OFFSETS = {
    "baseline": [(-1.0, -0.6), (0.2, 0.4), (-0.5, -0.5)],  # repeat means -0.8, +0.3, -0.5
    "wide": [(-1.7, -1.7), (-1.8, -1.8), (-1.9, -1.9)],  # mean -1.8: MARGINAL (limit 2 N)
    "narrow": [(-3.0, -3.0), (-3.0, -3.0), (-3.0, -3.0)],  # -3 N: FAIL (limit 2 N)
}


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synth")
    synth = plan_protocol(
        folder,
        protocol_text(CONFIGS, published={"baseline": (58.0, 1.0), "wide": (106.0, 2.0)}),
    )
    for name, _ in CONFIGS:
        predicted = synth.predicted_scale_n(name)
        for repeat, pair in enumerate(OFFSETS[name]):
            synth.samples[(name, repeat)] = [predicted + offset for offset in pair]
    return synth


@pytest.fixture(scope="module")
def run(synthetic, tmp_path_factory):
    log = write_log(tmp_path_factory.mktemp("log") / "run.mcap", synthetic)
    return build_report([log]).runs[0]


def test_statistics_by_hand(synthetic, run):
    base = run.configurations[0]
    p = synthetic.predicted_scale_n("baseline")
    # Repeat means p - 0.8, p + 0.3, p - 0.5: mean p - 1/3, sd sqrt((0.4667² + 0.6333² +
    # 0.1667²) / 2) = 0.568624, 95 % half-width 4.302653 x 0.568624 / sqrt(3) = 1.412540.
    assert [r.measured_n for r in base.repeats] == pytest.approx([p - 0.8, p + 0.3, p - 0.5])
    assert base.measured.n == 3
    assert base.measured.mean == pytest.approx(p - 1.0 / 3.0)
    assert base.measured.sd == pytest.approx(0.568624, abs=1e-6)
    assert base.measured.half_width == pytest.approx(1.412540, abs=1e-6)
    assert base.difference_n == pytest.approx(-1.0 / 3.0)
    assert base.relative_error == pytest.approx(-1.0 / 3.0 / p)
    assert base.limit_n == pytest.approx(max(2.0, 0.1 * p))


def test_recomputed_prediction_matches_the_planner(synthetic, run):
    """States at the planned motor positions with the planned currents: F = J^-T tau through the
    calibration and forward kinematics must give the planner's IK-based prediction."""
    for config in run.configurations:
        planned = synthetic.predicted_scale_n(config.name)
        assert config.predicted.mean == pytest.approx(planned, rel=1e-9)
        assert config.model_only_n == pytest.approx(planned, rel=1e-12)
        assert config.cross_check.agrees is True


def test_verdicts_pass_marginal_fail(run):
    verdicts = {c.name: c.verdict for c in run.configurations}
    assert verdicts == {"baseline": Verdict.PASS, "wide": Verdict.MARGINAL, "narrow": Verdict.FAIL}
    assert run.outcome is Outcome.FAIL


def test_only_stable_readings_inside_the_window_count(run):
    for config in run.configurations:
        for repeat in config.repeats:
            assert len(repeat.samples_n) == 2
            assert 999.0 not in repeat.samples_n  # the unstable reading at the window's start
            assert OUTSIDE_WINDOW_N not in repeat.samples_n  # stable, but during the ramp


def test_expectation_and_finding_in_words(synthetic, run):
    wide = run.configurations[1]
    p = synthetic.predicted_scale_n("wide")
    assert wide.expectation == (
        f"F_x at the scale within max(2 N, 10 % of {p:.1f} N) = 2.0 N of the prediction {p:.1f} N"
    )
    assert wide.finding.startswith(f"measured {p - 1.8:.1f} ± ")
    assert "(95 % CI, n = 3), -1.8 N" in wide.finding


def test_ratios_to_the_baseline(synthetic, run):
    rows = {r.configuration: r for r in run.ratios}
    base = run.configurations[0]
    wide = run.configurations[1]
    assert rows["baseline"].measured.value == 1.0
    assert rows["wide"].measured.value == pytest.approx(wide.measured.mean / base.measured.mean)
    assert rows["wide"].predicted.value == pytest.approx(
        synthetic.predicted_scale_n("wide") / synthetic.predicted_scale_n("baseline")
    )
    assert rows["wide"].published.value == pytest.approx(106.0 / 58.0)
    assert rows["wide"].published.uncertainty == pytest.approx(
        106.0 / 58.0 * math.hypot(2.0 / 106.0, 1.0 / 58.0)
    )
    assert rows["narrow"].published.value is None


def test_abort_in_the_second_configuration(synthetic, tmp_path):
    wide_sample = next(
        s.index for s in synthetic.plan.steps if s.configuration == "wide" and s.repeat == 1
    )
    log = write_log(tmp_path / "aborted.mcap", synthetic, abort_at_step=wide_sample)
    (run,) = build_report([log]).runs
    verdicts = [c.verdict for c in run.configurations]
    assert verdicts == [Verdict.PASS, Verdict.ABORTED, Verdict.SKIPPED]
    assert run.configurations[1].measured.n == 1  # the first repeat finished before the fault
    assert run.outcome is Outcome.ABORTED
    assert run.run_reason == "DeviceTimeout: synthetic fault"


def test_a_failure_before_the_abort_makes_the_outcome_fail(synthetic, tmp_path):
    """A configuration that finished and failed is a finding about the leg: the report says
    fail even though the run aborted later (and the run outcome stays in the report)."""
    from dataclasses import replace

    p = synthetic.predicted_scale_n("baseline")
    samples = dict(synthetic.samples)
    for repeat in range(3):
        samples[("baseline", repeat)] = [p - 5.0, p - 5.0]
    first_wide = next(s.index for s in synthetic.plan.steps if s.configuration == "wide")
    log = write_log(
        tmp_path / "fail_then_abort.mcap",
        replace(synthetic, samples=samples),
        abort_at_step=first_wide,
    )
    (run,) = build_report([log]).runs
    assert [c.verdict for c in run.configurations] == [
        Verdict.FAIL,
        Verdict.ABORTED,
        Verdict.SKIPPED,
    ]
    assert run.run_outcome == "aborted"
    assert run.outcome is Outcome.FAIL


def test_currents_other_than_the_live_prediction_raise_a_warning(synthetic, tmp_path):
    from dataclasses import replace

    halved = replace(synthetic, current_factor=0.5)
    log = write_log(tmp_path / "halved.mcap", halved)
    (run,) = build_report([log]).runs
    base = run.configurations[0]
    assert base.predicted.mean == pytest.approx(0.5 * synthetic.predicted_scale_n("baseline"))
    assert base.cross_check.agrees is False
    assert any("differs from the log's /model/prediction" in w for w in run.warnings)

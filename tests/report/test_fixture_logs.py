"""The report of the fixture logs made by the simulated rig: pass, weak motor, aborted, cut."""

from __future__ import annotations

import numpy as np
import pytest

from benchrig.record import open_log
from benchrig.report import Outcome, Verdict, build_report


def _configs(path):
    (run,) = build_report([path]).runs
    return run, {c.name: c for c in run.configurations}


def test_correct_twin_passes_every_configuration(fixture_logs):
    run, configs = _configs(fixture_logs["pass"])
    assert run.outcome is Outcome.PASS and run.run_outcome == "completed"
    assert list(configs) == ["baseline", "elongated-N"]
    for config in configs.values():
        assert config.verdict is Verdict.PASS, config.finding
        assert config.measured.n == 2
        assert config.cross_check.agrees is True
        assert abs(config.relative_error) < 0.08


def test_measured_means_are_the_samples_the_runner_kept(fixture_logs):
    """Independent of the windowing: the runner logged each kept reading as ``measured_n`` of
    its live prediction; the per-repeat means must be those readings' means."""
    _, configs = _configs(fixture_logs["pass"])
    live = open_log(fixture_logs["pass"]).table("/model/prediction")
    for name, config in configs.items():
        rows = live[live["configuration"] == name]
        for repeat in config.repeats:
            kept = rows[rows["repeat"] == repeat.repeat]["measured_n"].to_numpy()
            assert repeat.samples_n == pytest.approx(tuple(kept))
            assert repeat.measured_n == pytest.approx(float(np.mean(kept)))
            # ...and the recomputed prediction is the runner's live one (same motor states).
            predicted = rows[rows["repeat"] == repeat.repeat]["scale_force_n"].to_numpy()
            assert repeat.predicted_scale_n == pytest.approx(float(np.mean(predicted)), rel=1e-6)


def test_weak_motor_fails_naming_both_configurations(fixture_logs):
    run, configs = _configs(fixture_logs["weak"])
    assert run.outcome is Outcome.FAIL
    assert {n for n, c in configs.items() if c.verdict is Verdict.FAIL} == {
        "baseline",
        "elongated-N",
    }
    for config in configs.values():
        # 30 % weaker motors: about a third below the prediction from the reported currents.
        assert -0.45 < config.relative_error < -0.25
        assert "F_x at the scale within" in config.expectation


def test_aborted_run_is_aborted_with_the_unfinished_configurations_marked(fixture_logs):
    run, configs = _configs(fixture_logs["silent"])
    assert run.run_outcome == "aborted" and "motor A stopped answering" in run.run_reason
    assert run.outcome is Outcome.ABORTED
    assert configs["baseline"].verdict is Verdict.ABORTED  # started, one repeat of two done
    assert configs["baseline"].measured.n == 1
    assert "1 of 2 repeats complete" in configs["baseline"].reason
    assert configs["elongated-N"].verdict is Verdict.SKIPPED
    assert configs["elongated-N"].reason.startswith("not reached")


def test_truncated_log_judges_what_it_holds(fixture_logs):
    run, configs = _configs(fixture_logs["truncated"])
    assert run.run_outcome == "unknown"
    assert run.outcome is Outcome.ABORTED
    assert configs["baseline"].verdict is Verdict.PASS  # both repeats are in the readable part
    assert configs["elongated-N"].verdict is Verdict.ABORTED
    assert any("cut short" in line for line in run.integrity)


def test_several_logs_give_one_report_and_a_trend(fixture_logs):
    report = build_report([fixture_logs["pass"], fixture_logs["weak"]])
    assert report.outcome is Outcome.FAIL and report.exit_code == 1
    (trend,) = report.trends
    assert trend.protocol == "quick_pull"
    assert set(trend.run_labels) == {"quick_pull_pass.mcap", "quick_pull_weak_motor.mcap"}
    series = dict(trend.series)
    assert [p.verdict for p in series["baseline"]] == [Verdict.PASS, Verdict.FAIL]  # time order

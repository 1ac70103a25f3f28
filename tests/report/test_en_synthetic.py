"""Verdicts on E_n from synthetic logs whose numbers are known by construction.

The motor states of every window are the planned ones, so the report's propagated u_p is the
planner's ``predicted_scale_u_n``; every repeat reads the same value, so the measured mean has
no scatter and u_m is the display step's d/√12 alone (k = 2). E_n is then set by hand.
"""

from __future__ import annotations

import math

import pytest
from report_synth import plan_protocol, protocol_text, write_log

from benchrig.plan import RampCurrentStep
from benchrig.protocol import load_rig
from benchrig.report import Verdict, build_report, to_json_dict

CONFIGS = [("baseline", "baseline"), ("wide", "elongated-N"), ("narrow", "retracted-BC")]
#: The E_n each configuration is given: inside, in the marginal band (0.8, 1], outside.
TARGET_EN = {"baseline": 0.5, "wide": -0.9, "narrow": 1.3}


def _ramp(synth, name: str) -> RampCurrentStep:
    return next(
        s
        for s in synth.plan.steps
        if s.configuration == name and isinstance(s, RampCurrentStep) and s.params.predicted_scale_n
    )


def _allowed_n(synth, name: str) -> float:
    """√(U_m² + U_p²): U_p from the plan, U_m the display step's (no scatter)."""
    u_p = _ramp(synth, name).params.predicted_scale_u_n
    assert u_p is not None and u_p > 0.0
    u_m = synth.plan.uncertainty.scale_display_step_n / math.sqrt(12.0)
    return 2.0 * math.hypot(u_p, u_m)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    text = protocol_text(CONFIGS, published={"baseline": (58.0, 1.0), "wide": (106.0, 2.0)})
    text = text.replace("default: {abs: 2 N, rel: 10 %}", "default: {criterion: en}")
    synth = plan_protocol(tmp_path_factory.mktemp("synth"), text)
    for name, _ in CONFIGS:
        value = synth.predicted_scale_n(name) + TARGET_EN[name] * _allowed_n(synth, name)
        for repeat in range(3):
            synth.samples[(name, repeat)] = [value, value]
    return synth


@pytest.fixture(scope="module")
def report(synthetic, tmp_path_factory):
    log = write_log(tmp_path_factory.mktemp("log") / "run.mcap", synthetic)
    return build_report([log])


def test_en_by_hand_and_its_verdicts(synthetic, report):
    (run,) = report.runs
    verdicts = {c.name: c.verdict for c in run.configurations}
    assert verdicts == {"baseline": Verdict.PASS, "wide": Verdict.MARGINAL, "narrow": Verdict.FAIL}
    for config in run.configurations:
        assert config.criterion == "en"
        assert config.comparison.en == pytest.approx(TARGET_EN[config.name], abs=1e-6)
        assert config.allowed_n == pytest.approx(_allowed_n(synthetic, config.name), rel=1e-6)
        assert f"E_n = {TARGET_EN[config.name]:+.2f}" in config.finding


def test_the_json_contract(synthetic, report):
    (run,) = to_json_dict(report)["runs"]
    for config in run["configurations"]:
        p, m = config["prediction_uncertainty"], config["measurement_uncertainty"]
        planned_u = _ramp(synthetic, config["name"]).params.predicted_scale_u_n
        assert p["u_n"] == pytest.approx(planned_u, rel=1e-5)
        assert (p["k"], p["method"], m["k"]) == (2.0, "linear", 2.0)
        # No scatter, no stated accuracy: the display step alone.
        step_u = synthetic.plan.uncertainty.scale_display_step_n / math.sqrt(12.0)
        assert m["contributions"] == {
            "display step": pytest.approx(step_u, abs=1e-6),
            "repeatability": 0.0,
        }
        assert config["criterion"] == "en"
        assert config["en"] == pytest.approx(TARGET_EN[config["name"]], abs=1e-5)
    ratios = {r["configuration"]: r for r in run["ratios"]}
    assert ratios["baseline"]["predicted"] == {"value": 1.0, "uncertainty": 0.0}
    for name in ("wide", "narrow"):
        assert ratios[name]["predicted"]["uncertainty"] > 0.0


def test_a_common_torque_constant_error_cancels_in_the_ratios(report):
    (run,) = report.runs
    base, wide = run.configurations[0], run.configurations[1]
    p_base, p_wide = base.comparison.prediction, wide.comparison.prediction
    assert p_base is not None and p_wide is not None
    row = next(r for r in run.ratios if r.configuration == "wide")
    assert row.predicted.value is not None and row.predicted.uncertainty is not None
    rel_ratio = row.predicted.uncertainty / row.predicted.value
    # Independent, the relative uncertainties would add in quadrature; the 5 % shared by both
    # configurations drops out of the ratio.
    independent = math.hypot(p_base.u_n / p_base.value_n, p_wide.u_n / p_wide.value_n)
    kt = 0.05
    assert rel_ratio < math.sqrt(independent**2 - 2 * kt**2) + 1e-9


def test_the_ordering_against_the_published_one(report):
    (run,) = to_json_dict(report)["runs"]
    order = run["ordering"]
    configs = {c["name"]: c for c in run["configurations"]}
    by_prediction = sorted(configs, key=lambda n: configs[n]["predicted"]["mean_n"])
    by_measurement = sorted(configs, key=lambda n: configs[n]["measured"]["mean_n"])
    assert order["published"] == ["baseline", "wide"]
    assert order["predicted"] == by_prediction
    assert order["measured"] == by_measurement
    restricted = [n for n in by_prediction if n in ("baseline", "wide")]
    assert order["reproduced_by_prediction"] is (restricted == ["baseline", "wide"])
    assert order["predicted_other_end"] == []  # the poses start no stance
    assert order["reproduced_at_other_end"] is None
    assert "published order baseline < wide" in order["words"]


def test_without_published_values_the_ordering_has_no_published_list(tmp_path):
    text = protocol_text(CONFIGS[:2], repeats=1)
    synth = plan_protocol(tmp_path, text)
    for name, _ in CONFIGS[:2]:
        synth.samples[(name, 0)] = [synth.predicted_scale_n(name)] * 2
    (run,) = to_json_dict(build_report([write_log(tmp_path / "run.mcap", synth)]))["runs"]
    assert "published" not in run["ordering"]
    assert run["ordering"]["reproduced_by_prediction"] is None
    assert run["configurations"][0]["criterion"] == "tolerance"


def test_monte_carlo_when_the_rig_asks_agrees_with_linear(synthetic, report, tmp_path):
    text = load_rig(None).source.raw.decode().replace("method: linear", "method: monte-carlo")
    rig = tmp_path / "rig.yaml"
    rig.write_text(text)
    mc = plan_protocol(tmp_path, synthetic.protocol_raw.decode(), rig)
    mc.samples.update(synthetic.samples)
    (run,) = build_report([write_log(tmp_path / "mc.mcap", mc)]).runs
    (linear,) = report.runs
    for ours, theirs in zip(run.configurations, linear.configurations, strict=True):
        p_mc, p_lin = ours.comparison.prediction, theirs.comparison.prediction
        assert p_mc is not None and p_lin is not None
        assert p_mc.method == "monte-carlo" and p_mc.interval is not None
        assert p_mc.u_n == pytest.approx(p_lin.u_n, rel=0.10)
    rows = {r.configuration: r.predicted.uncertainty for r in run.ratios}
    assert rows["wide"] is not None and rows["wide"] > 0.0


def test_a_stated_friction_is_subtracted_from_each_torque(synthetic, report, tmp_path):
    """A rig that states its joints' friction f: the judged prediction is F = J^-T tau with
    each |tau| less f (a clamped foot at stall), and its uncertainty counts f's."""
    text = load_rig(None).source.raw.decode()
    old = "friction: {value: 0 N·m, u: 0.02 N·m}"
    assert old in text
    rig = tmp_path / "rig.yaml"
    rig.write_text(text.replace(old, "friction: {value: 0.1 N·m, u: 0.05 N·m}"))
    rubbing = plan_protocol(tmp_path, synthetic.protocol_raw.decode(), rig)
    rubbing.samples.update(synthetic.samples)
    (run,) = build_report([write_log(tmp_path / "friction.mcap", rubbing)]).runs
    (free,) = report.runs
    kt = synthetic.plan.torque_constant_nm_per_a["A"]
    for ours, theirs in zip(run.configurations, free.configurations, strict=True):
        assert ours.predicted.mean is not None and theirs.predicted.mean is not None
        # Both motors carry k_t x 1 A: the force scales with (k_t - f) / k_t.
        assert ours.predicted.mean == pytest.approx(theirs.predicted.mean * (kt - 0.1) / kt)
        assert ours.cross_check.agrees is True  # the live prediction has no friction: neither
        p = ours.comparison.prediction
        assert p is not None and "friction A" in p.contributions

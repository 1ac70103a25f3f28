"""Readings typed off the display, judged over the interval they were read in: the paper's
manual crane scale on the simulated rig, the twin's operator reading it as a person does;
peak-hold readings against the largest prediction of the hold."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import open_log
from benchrig.report.api import build_report
from benchrig.report.predict import pair_states, predict
from benchrig.report.render_json import render_json
from benchrig.report.source import read_run
from benchrig.runner import RunOptions, run_plan

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"


def _run(tmp: Path, protocol_name: str, rig_text: str) -> tuple[Path, dict]:
    rig_path = tmp / "manual-rig.yaml"
    rig_path.write_text(rig_text)
    protocol, rig = load_protocol(FIXTURES / protocol_name), load_rig(rig_path)
    plan = make_plan(protocol, rig)
    result = run_plan(plan, protocol, rig, lambda text, action: "yes", RunOptions(out_dir=tmp))
    assert result.outcome == "completed", result.reason
    # What report.json holds, without drawing the HTML report's figures.
    report = json.loads(render_json(build_report([result.log_path])))
    return result.log_path, report


@pytest.fixture(scope="module")
def one_pull_manual(tmp_path_factory: pytest.TempPathFactory, rig_text) -> tuple[Path, dict]:
    return _run(tmp_path_factory.mktemp("manual"), "one_pull.yaml", rig_text())


def test_one_pull_with_a_manual_scale_is_judged(one_pull_manual):
    _, report = one_pull_manual
    (config,) = report["runs"][0]["configurations"]
    assert config["verdict"] in {"PASS", "MARGINAL", "FAIL"}
    assert "no prediction" not in config["reason"]
    assert config["predicted"]["mean_n"] is not None and config["predicted"]["mean_n"] > 10.0
    assert config["measured"]["mean_n"] is not None
    assert report["runs"][0]["rehearsal"] is False


def test_each_typed_reading_is_judged_over_the_interval_it_was_read(one_pull_manual):
    log_path, report = one_pull_manual
    log = open_log(log_path)
    prompts = log.table("/protocol/prompt")
    readings = prompts[prompts["outcome"] == "reading"]
    assert list(readings["answered_by"]) == ["simulated-operator"] * 2
    (repeat,) = report["runs"][0]["configurations"][0]["repeats"]
    windows = repeat["windows"]
    assert len(windows) == 2  # one per reading
    for window, (_, row) in zip(windows, readings.iterrows(), strict=True):
        # From the prompt appearing to its answer: the twin's operator watched the display
        # settle (a person's time, never a sub-millisecond window) ...
        assert (window["start_ns"], window["end_ns"]) == (row["asked_ns"], row["answered_ns"])
        assert window["duration_s"] >= 0.25
        # ... and the reading itself is the sample typed at the answer.
        assert window["sample_times_ns"] == [row["answered_ns"]]
    assert repeat["motor_states"] >= 100
    assert repeat["live_prediction_scale_n"] == pytest.approx(repeat["predicted_scale_n"], rel=0.02)


def test_a_peak_reading_is_compared_with_the_largest_prediction_since_the_clamp(tmp_path, rig_text):
    log_path, report = _run(tmp_path, "peak_pull.yaml", rig_text())
    source = read_run(log_path)
    clamp = next(s for s in source.steps if s.kind == "clamp")
    (repeat,) = report["runs"][0]["configurations"][0]["repeats"]
    (window,) = repeat["windows"]
    # The window is the whole pull: from the clamp (where the peak hold is reset) to the answer.
    assert window["start_ns"] == source.events[clamp.index].end_ns
    log = open_log(log_path)
    prompts = log.table("/protocol/prompt")
    assert "reset the crane scale's peak hold" in prompts["text"].iloc[0]
    reading = prompts[prompts["outcome"] == "reading"].iloc[0]
    assert bool(reading["peak"]) and reading["action"] == "read_scale peak"
    assert window["end_ns"] == reading["answered_ns"]
    frames = {m: log.columns(f"/motor/{m}/state") for m in ("A", "D")}
    states = pair_states(frames, window["start_ns"], window["end_ns"])
    config = source.configurations[0]
    over_pull = predict(config.lengths, source.motors, source.scale_sign, states, "down").scale_n
    assert repeat["predicted_scale_n"] == pytest.approx(float(np.nanmax(over_pull)), abs=1e-6)
    assert repeat["motor_states"] == 1  # the state of the largest prediction
    # The largest is the 1 A pull, about twice the 0.5 A hold the reading was typed in.
    last_hold = over_pull[-20:]
    assert repeat["predicted_scale_n"] > 1.8 * float(np.nanmean(last_hold))
    # The twin's operator typed the peak-hold value, not what the display showed at 0.5 A.
    assert repeat["measured_n"] > 1.5 * float(np.nanmean(last_hold))


HELD_PULL = """\
protocol: held_pull
configurations:
  - {name: baseline, preset: baseline}
steps:
  - set_geometry: {}
  - pose: {foot: [-2 cm, -20 cm], speed: 0.3 m/s}
  - clamp: {}
  - ramp_current: {to: 1 A, duration: 0.2 s}
  - sample_scale: {samples: 3}
  - ramp_current: {to: 0 A, duration: 0.1 s}
  - release: {}
"""


def test_the_hold_limit_counts_the_time_waited_over_every_prompt_of_the_hold(tmp_path, rig_text):
    """Each reading takes the person 0.6 s; with a 1 s limit the first fits, the second runs
    the hold out after 0.4 s of its own, and the third is not asked."""
    rig_path = tmp_path / "rig.yaml"
    rig_path.write_text(rig_text(hold_s=1.0))
    protocol_path = tmp_path / "held_pull.yaml"
    protocol_path.write_text(HELD_PULL)
    protocol, rig = load_protocol(protocol_path), load_rig(rig_path)

    def person(text: str, action: str | None) -> str:
        if action is None or not action.startswith("read_scale"):
            return "y"
        time.sleep(0.6)
        return "1.0 kg"

    sims: list = []
    options = RunOptions(out_dir=tmp_path, rehearse=True, on_session=lambda s: sims.append(s.sim))
    result = run_plan(make_plan(protocol, rig), protocol, rig, person, options)
    assert result.outcome == "completed", result.reason
    log = open_log(result.log_path)
    assert log.metadata["benchrig"]["rehearsal"] == "true"
    prompts = log.table("/protocol/prompt")
    readings = prompts[prompts["expects"] == "reading"]
    assert list(readings["outcome"]) == ["reading", "reading"]
    first, second = readings.iloc[0], readings.iloc[1]
    assert pd.isna(first["held_until_ns"])
    waited_first_s = (first["answered_ns"] - first["asked_ns"]) / 1e9
    held_second_s = (second["held_until_ns"] - second["asked_ns"]) / 1e9
    assert waited_first_s + held_second_s == pytest.approx(1.0, abs=0.05)
    assert second["held_until_ns"] < second["answered_ns"]
    assert set(prompts["answered_by"]) == {"operator"}
    # The twin did the physical part the person confirmed; the readings were the person's.
    assert [asked for asked, _ in sims[0].operator.transcript] == ["clamp", "release"]

"""The run story told from the log: what ran, steps with timings, and the problems found."""

from __future__ import annotations

import json
import time

import pytest
from recordkit import METADATA, frame

from benchrig.record import Recorder, describe, open_log

MS = 1_000_000


def _step(event: str, index: int, label: str, **extra: object) -> dict[str, object]:
    return {
        "event": event,
        "index": index,
        "kind": "ramp",
        "label": label,
        "configuration": "baseline",
        "repeat": 1,
        **extra,
    }


@pytest.fixture(scope="module")
def story(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """A run with three steps: one fine, one failed, one never ended; CAN at 1 kHz with a
    600 ms silence inside the failed step and a 400 ms one between steps; an error event."""
    path = tmp_path_factory.mktemp("story") / "story.mcap"
    t0 = time.time_ns()
    rec = Recorder(path)
    rec.start(METADATA, [])
    step = "/protocol/step"
    rec.write(step, _step("start", 0, "ramp A"), t0 + 100 * MS)
    rec.write(step, _step("end", 0, "ramp A", ok=True, detail="done"), t0 + 1100 * MS)
    rec.write(step, _step("start", 1, "ramp D"), t0 + 1600 * MS)
    rec.write(step, _step("end", 1, "ramp D", ok=False, detail="scale unstable"), t0 + 3100 * MS)
    rec.write(step, _step("start", 2, "hold"), t0 + 3200 * MS)
    rec.write(
        "/run/event",
        {"level": "error", "source": "motor D", "message": "over-temperature"},
        t0 + 3300 * MS,
    )
    i = 0
    for t in range(3500):
        if not (1150 <= t < 1550 or 2000 <= t < 2600):
            rec.write_can(frame(i), "rx", "can0", t0 + t * MS)
            i += 1
    rec.close("aborted", "FaultError: motor D over-temperature", "Traceback ...", 3)
    return describe(open_log(path))


def test_the_run_is_named_with_its_outcome(story) -> None:
    run = story["run"]
    assert run["protocol"] == "protocols/pull_force.yaml"
    assert run["rig"] == "simulated-bench"
    assert run["simulated"] is True
    assert (run["outcome"], run["reason"], run["exit_code"]) == (
        "aborted",
        "FaultError: motor D over-temperature",
        3,
    )
    assert run["operator"] == "ada" and run["host"] == "bench-pc"
    assert run["ended"] is True


def test_steps_are_paired_with_their_timings(story) -> None:
    steps = story["steps"]
    assert [s["label"] for s in steps] == ["ramp A", "ramp D", "hold"]
    assert steps[0]["duration_s"] == pytest.approx(1.0)
    assert steps[1]["duration_s"] == pytest.approx(1.5)
    assert steps[1]["ok"] is False and steps[1]["detail"] == "scale unstable"
    assert steps[2]["end_s"] is None and steps[2]["duration_s"] is None
    assert steps[0]["start_s"] == pytest.approx(0.1)


def test_problems_name_the_failed_and_unfinished_steps_the_gap_and_the_outcome(story) -> None:
    problems = story["problems"]
    kinds = [p["kind"] for p in problems]
    assert "step_failed" in kinds and "step_not_ended" in kinds and "outcome" in kinds
    gaps = [p for p in problems if p["kind"] == "gap"]
    assert len(gaps) == 1
    assert gaps[0]["topic"] == "/can/rx"
    assert gaps[0]["gap_s"] == pytest.approx(0.601, abs=1e-6)
    assert gaps[0]["at_s"] == pytest.approx(1.999, abs=0.01)  # from the first message
    assert any(p["kind"] == "event" and "over-temperature" in p["message"] for p in problems)
    assert "truncated" not in kinds and "not_ended" not in kinds


def test_channels_have_counts_and_rates(story) -> None:
    channels = {c["topic"]: c for c in story["channels"]}
    assert channels["/can/rx"]["messages"] == 2500
    assert channels["/can/rx"]["rate_hz"] == pytest.approx(2499 / 3.499, rel=1e-3)
    assert channels["/protocol/step"]["messages"] == 5
    assert story["duration_s"] == pytest.approx(3.5, abs=0.01)


def test_the_story_is_plain_json(story) -> None:
    text = json.dumps(story, allow_nan=False)
    assert json.loads(text)["schema_version"] == 2


def test_repeats_count_from_1_as_in_validate_and_the_report(story) -> None:
    # The log's repeat is the 0-based index (1 here): the story shows the second repeat as 2.
    assert {s["repeat"] for s in story["steps"]} == {2}


def test_a_warning_event_is_a_problem_and_replay_says_so(tmp_path, run_cli) -> None:
    path = tmp_path / "warned.mcap"
    t0 = time.time_ns()
    rec = Recorder(path)
    rec.start(METADATA, [])
    rec.write("/protocol/step", _step("start", 0, "hold", repeat=0), t0 + 10 * MS)
    rec.write(
        "/run/event",
        {"level": "warning", "source": "motor A", "message": "missed a reply (1 in a row)"},
        t0 + 20 * MS,
    )
    rec.write("/run/event", {"level": "info", "source": "runner", "message": "fine"}, t0 + 25 * MS)
    rec.write("/protocol/step", _step("end", 0, "hold", repeat=0, ok=True), t0 + 30 * MS)
    rec.close("completed", "all steps done", None, 0)
    problems = describe(open_log(path))["problems"]
    assert [(p["kind"], p["level"]) for p in problems] == [("event", "warning")]
    assert "motor A: missed a reply" in problems[0]["message"]
    result = run_cli("replay", str(path))
    assert result.exit_code == 0
    assert "no problems found" not in result.stdout
    assert "missed a reply (1 in a row)" in result.stdout

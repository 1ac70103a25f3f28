"""Progress of `benchrig run` against the plan: planned seconds done (not steps), the time left
at the run's pace, and lines on stderr without a terminal, repeats counted from 1."""

from __future__ import annotations

import io
import time
from pathlib import Path

import pytest
from rich.console import Console

from benchrig.cli.progress import LineProgress, PlanClock, progress_for, step_text
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan

ONE_PULL = Path(__file__).resolve().parents[2] / "fixtures" / "protocols" / "one_pull.yaml"


@pytest.fixture(scope="module")
def plan():
    return make_plan(load_protocol(ONE_PULL), load_rig(None))


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock(monkeypatch):
    fake = Clock()
    monkeypatch.setattr(time, "monotonic", fake)
    return fake


def test_the_clock_counts_planned_seconds_and_scales_the_rest_by_the_pace(plan, clock):
    c = PlanClock(plan)
    c.start()
    durations = [s.duration_s for s in plan.steps]
    c.at(plan.steps[3])
    assert c.planned_done_s == pytest.approx(sum(durations[:3]))
    assert c.steps_done == 3
    # Before 2 planned seconds the plan itself is the estimate.
    c.at(plan.steps[1])
    clock.now += 10.0
    assert c.left_s == pytest.approx(c.plan_s - durations[0])
    # Later, twice as slow as planned so far: the rest is expected to take twice its plan.
    c.plan_s, c.planned_done_s = 40.0, 10.0
    clock.now = c.started + 20.0
    assert c.left_s == pytest.approx(2 * 30.0)
    c.at(plan.steps[-1])
    assert f"step {len(plan.steps)}/{len(plan.steps)}" in c.describe()


def test_without_a_terminal_progress_is_lines_naming_the_repeat_from_1(plan, clock):
    out = io.StringIO()
    err = Console(file=out, force_terminal=False, width=300)
    lines = progress_for(plan, Console(file=io.StringIO(), force_terminal=False), err)
    assert isinstance(lines, LineProgress)
    with lines:
        lines.started()
        for step in plan.steps:
            lines.step(step)
    text = out.getvalue().splitlines()
    groups = {(s.configuration, s.repeat) for s in plan.steps}
    assert len(text) == len(groups)  # one line per configuration and repeat
    assert all(line.startswith("progress: ") for line in text)
    repeated = next(s for s in plan.steps if s.repeat is not None)
    assert step_text(repeated).startswith(f"{repeated.configuration} #{repeated.repeat + 1}:")
    assert any(" #1: " in line for line in text)


def test_a_long_step_gets_a_line_every_few_seconds(plan):
    out = io.StringIO()
    lines = LineProgress(plan, Console(file=out, force_terminal=False, width=300), every_s=0.05)
    with lines:
        lines.started()
        lines.step(plan.steps[0])
        time.sleep(0.4)
    assert len(out.getvalue().splitlines()) >= 3

"""Runs on the simulated rig for the runner tests: plan, run, and the twins to inspect."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import BenchLog, open_log
from benchrig.runner import RunOptions, RunResult, run_plan

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"


@dataclass
class TwinRun:
    """A finished run and what the twins saw of it."""

    result: RunResult
    log: BenchLog
    sim: Any  # benchrig.sim.SimulatedBench (closed, counters kept)
    plan: Any


def _yes(text: str, action: str | None) -> str:
    return "yes"


def twin_runner(out_dir: Path):
    """A function running a fixture protocol on the built-in simulated rig."""

    def run(name: str, faults: list[str] | None = None, **options: Any) -> TwinRun:
        protocol, rig = load_protocol(FIXTURES / name), load_rig(None)
        plan = make_plan(protocol, rig)
        seen: dict[str, Any] = {}
        result = run_plan(plan, protocol, rig, _yes, RunOptions(
            out_dir=out_dir, sim_faults=faults or [],
            on_session=lambda session: seen.setdefault("sim", session.sim), **options))
        return TwinRun(result, open_log(result.log_path), seen.get("sim"), plan)

    return run


@pytest.fixture
def run_on_twin(tmp_path: Path):
    """``run_on_twin("one_pull.yaml", faults=[...])`` -> TwinRun (a fresh run per test)."""
    return twin_runner(tmp_path)


@pytest.fixture(scope="module")
def quick_pull_run(tmp_path_factory: pytest.TempPathFactory) -> TwinRun:
    """One run of quick_pull.yaml shared by the tests of a module."""
    return twin_runner(tmp_path_factory.mktemp("quick"))("quick_pull.yaml")


@pytest.fixture(scope="module")
def one_pull_run(tmp_path_factory: pytest.TempPathFactory) -> TwinRun:
    """One run of one_pull.yaml shared by the tests of a module."""
    return twin_runner(tmp_path_factory.mktemp("one"))("one_pull.yaml")

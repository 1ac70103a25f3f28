"""Shared test fixtures: the in-process CLI runner, runs on the simulated rig, a thread guard."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from benchrig.cli import main
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import BenchLog, open_log
from benchrig.runner import RunOptions, RunResult, run_plan

#: Threads that libraries keep for the life of the process (not ours to join).
FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "protocols"

_PERSISTENT_THREAD_PREFIXES = ("rerun", "pydevd", "asyncio_")


@pytest.fixture(autouse=True, scope="session")
def _stance_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Stances kept for this session only (nothing written to the user's cache folder)."""
    from benchrig.protocol.stance_cache import CACHE_ENV

    before = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(tmp_path_factory.mktemp("stance-cache"))
    yield
    if before is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = before


@dataclass
class CliResult:
    """Exit code and captured output of one in-process `benchrig` invocation."""

    exit_code: int
    stdout: str
    stderr: str


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    """Run `benchrig ARGS...` in this process and return its exit code and output."""

    def invoke(*args: str) -> CliResult:
        capsys.readouterr()
        try:
            main(list(args))
            code = 0
        except SystemExit as done:
            code = done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
        out, err = capsys.readouterr()
        return CliResult(code, out, err)

    return invoke


def _ours(thread: threading.Thread) -> bool:
    return thread.is_alive() and not thread.name.startswith(_PERSISTENT_THREAD_PREFIXES)


def _pty_fds() -> set[str]:
    """The pseudo-terminal file descriptors this process holds."""
    found = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith(("/dev/pts/", "/dev/ptmx")):
            found.add(f"{fd}->{target}")
    return found


@pytest.fixture(autouse=True)
def no_leaks() -> Iterator[None]:
    """Fail a test that leaves a thread of its own running (a bus, a port, a recorder) or a
    pseudo-terminal open (a twin's serial port)."""
    before = set(threading.enumerate())
    ptys_before = _pty_fds()
    yield
    deadline = time.monotonic() + 2.0
    while True:
        leaked = [t for t in threading.enumerate() if t not in before and _ours(t)]
        if not leaked or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert not leaked, f"threads left running: {[t.name for t in leaked]}"
    ptys = _pty_fds() - ptys_before
    assert not ptys, f"pty fds left open: {sorted(ptys)}"


@dataclass
class TwinRun:
    """A finished run and what the twins saw of it."""

    result: RunResult
    log: BenchLog
    sim: Any  # benchrig.sim.SimulatedBench (closed, counters kept)
    plan: Any


def _yes(text: str, action: str | None) -> str:
    return "yes"


def twin_runner(out_dir: Path, rig_path: Path | None = None):
    """A function running a fixture protocol on the built-in simulated rig (or ``rig_path``,
    a simulated rig file)."""

    def run(name: str, faults: list[str] | None = None, **options: Any) -> TwinRun:
        protocol, rig = load_protocol(FIXTURES / name), load_rig(rig_path)
        plan = make_plan(protocol, rig)
        seen: dict[str, Any] = {}
        result = run_plan(
            plan,
            protocol,
            rig,
            _yes,
            RunOptions(
                out_dir=out_dir,
                sim_faults=faults or [],
                on_session=lambda session: seen.setdefault("sim", session.sim),
                **options,
            ),
        )
        return TwinRun(result, open_log(result.log_path), seen.get("sim"), plan)

    return run


@pytest.fixture
def run_on_twin(tmp_path: Path):
    """``run_on_twin("one_pull.yaml", faults=[...])`` -> TwinRun (a fresh run per test)."""
    return twin_runner(tmp_path)


@dataclass
class LiveTwinRun:
    """A twin run recorded live to Rerun as well: the run, its sink (closed, stats kept), and
    the .rrd the sink saved (in a folder of its own, not the run's output folder)."""

    run: TwinRun
    sink: Any  # benchrig.viz.RerunSink
    rrd: Path
    out_dir: Path  # what the run was given as --out: it holds the run directory alone


@pytest.fixture(scope="session")
def quick_pull_live(tmp_path_factory: pytest.TempPathFactory) -> LiveTwinRun:
    """One run of quick_pull.yaml for the whole session, with the live Rerun sink saving an
    .rrd: the runner's, the live view's and the log tests assert on this one run (nine real-time
    seconds each module would otherwise spend on its own run of the same protocol)."""
    from benchrig.viz import RerunSink, ViewerTarget

    out, views = tmp_path_factory.mktemp("quick"), tmp_path_factory.mktemp("quick-views")
    protocol, rig = load_protocol(FIXTURES / "quick_pull.yaml"), load_rig(None)
    plan = make_plan(protocol, rig)
    sink = RerunSink(ViewerTarget(save=views / "live.rrd"), plan=plan.to_json_dict())
    try:
        run = twin_runner(out)("quick_pull.yaml", extra_sinks=[sink])
    finally:
        sink.close()
    return LiveTwinRun(run, sink, views / "live.rrd", out)


@pytest.fixture(scope="session")
def quick_pull_run(quick_pull_live: LiveTwinRun) -> TwinRun:
    """The session's one run of quick_pull.yaml (see ``quick_pull_live``)."""
    return quick_pull_live.run


@pytest.fixture(scope="module")
def one_pull_run(tmp_path_factory: pytest.TempPathFactory) -> TwinRun:
    """One run of one_pull.yaml shared by the tests of a module."""
    return twin_runner(tmp_path_factory.mktemp("one"))("one_pull.yaml")


@dataclass
class CliRun:
    """One `benchrig run ... --json` in this process: exit code, summary, stderr, log path."""

    exit_code: int
    summary: dict[str, Any]
    stderr: str
    log_path: Path


@pytest.fixture(scope="session")
def cli_twin_run(tmp_path_factory: pytest.TempPathFactory) -> CliRun:
    """`benchrig run one_pull.yaml --json` on the simulated rig with MIT range overrides on both
    motors (V ±50 rad/s, T ±15 N·m: drivers and twins must agree) and a burst of 3 CAN error
    frames (warnings, not an abort), under umask 027; shared by the CLI, range and schema tests."""
    import contextlib
    import io
    import json
    from importlib import resources

    out = tmp_path_factory.mktemp("cli-run")
    rig_text = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()
    ranges = "    ranges: {v_max: 50 rad/s, t_max: 15 N·m}\n"
    for motor_id in ("104", "105"):
        rig_text = rig_text.replace(f"    id: {motor_id}\n", f"    id: {motor_id}\n{ranges}", 1)
    rig = out / "rig.yaml"
    rig.write_text(rig_text)
    stdout, stderr = io.StringIO(), io.StringIO()
    old_umask = os.umask(0o027)
    try:
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            args = ["run", str(FIXTURES / "one_pull.yaml"), "--rig", str(rig), "--out", str(out)]
            try:
                main([*args, "--sim-fault", "bus_errors=3@0.3", "--json"])
                code = 0
            except SystemExit as done:
                code = done.code if isinstance(done.code, int) else 1
    finally:
        os.umask(old_umask)
    summary = json.loads(stdout.getvalue())
    return CliRun(code, summary, stderr.getvalue(), Path(summary["log"]))


@pytest.fixture(scope="module")
def twin_runs(tmp_path_factory: pytest.TempPathFactory):
    """``twin_runs(name, faults=[...], rig_path=None)`` -> TwinRun: runs for module fixtures."""

    def make(
        name: str, faults: list[str] | None = None, rig_path: Path | None = None, **options: Any
    ) -> TwinRun:
        return twin_runner(tmp_path_factory.mktemp("twin"), rig_path)(name, faults, **options)

    return make

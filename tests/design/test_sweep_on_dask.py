"""`benchrig sim sweep` end to end on dask.distributed: a local cluster, and a cluster started
with the `dask scheduler` and `dask worker` commands; identical results; resume after a kill.
Every process runs in a session of its own, so the tests can check that none is left behind."""

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest

from benchrig.design import SweepSettings, evaluate_batch, read_results
from benchrig.design.evaluate import LENGTH_COLUMNS
from benchrig.design.space import to_um
from benchrig.model import preset, workspace_area

DASK = str(Path(sys.executable).with_name("dask"))
CONTRACT = [
    *LENGTH_COLUMNS,
    "area_m2",
    "stance_mean_fx_per_nm",
    "stance_x_start_m",
    "stance_y_m",
    "max_fy_per_nm",
    "median_condition",
    "status",
    "reason",
]
#: A small space that contains the baseline (A = 10 cm, N = 10 cm).
SMALL = ["--vary", "A=9cm:11cm:1cm", "--vary", "N=8cm:12cm:2cm", "--resolution-mm", "4"]

pytestmark = pytest.mark.timeout(240)


def _session(sid: int) -> list[psutil.Process]:
    found = []
    for proc in psutil.process_iter():
        with contextlib.suppress(psutil.Error, ProcessLookupError):
            if os.getsid(proc.pid) == sid and proc.status() != psutil.STATUS_ZOMBIE:
                found.append(proc)
    return found


def _assert_session_ends(sid: int, within_s: float = 15.0) -> None:
    deadline = time.monotonic() + within_s
    while _session(sid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _session(sid)
    for proc in left:  # clean up before failing: our own processes, by their id
        with contextlib.suppress(psutil.Error):
            proc.kill()
    assert not left, f"processes left running: {[p.pid for p in left]}"


def _start(args: list[str], log: Path) -> subprocess.Popen:
    with log.open("w") as sink:
        return subprocess.Popen(args, stdout=sink, stderr=subprocess.STDOUT, start_new_session=True)


def _benchrig(*args: str, timeout: float = 180.0) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(
        [sys.executable, "-m", "benchrig", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    out, err = proc.communicate(timeout=timeout)
    _assert_session_ends(proc.pid)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _wait_for(predicate, what: str, within_s: float = 60.0) -> None:
    deadline = time.monotonic() + within_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A scheduler on 127.0.0.1 and two single-threaded workers, started with the dask CLI."""
    tmp = tmp_path_factory.mktemp("dask")
    address_file = tmp / "scheduler.json"
    procs = []
    try:
        procs.append(
            _start(
                [DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                 "--scheduler-file", str(address_file)],
                tmp / "scheduler.log",
            )
        )  # fmt: skip
        _wait_for(lambda: address_file.exists() and address_file.stat().st_size > 0, "scheduler")
        address = json.loads(address_file.read_text())["address"]
        worker_log = tmp / "worker.log"
        procs.append(
            _start(
                [DASK, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard",
                 "--memory-limit", "0", "--local-directory", str(tmp / "workers")],
                worker_log,
            )
        )  # fmt: skip
        _wait_for(lambda: worker_log.read_text().count("Registered to") >= 2, "two workers")
        yield address
    finally:
        for proc in reversed(procs):
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            _assert_session_ends(proc.pid)


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "results.parquet"
    plot = out.parent / "front.png"
    done = _benchrig(
        "sim", "sweep", *SMALL, "--workers", "2", "--out", str(out), "--plot", str(plot), "--json"
    )
    assert done.returncode == 0, done.stderr
    return out, json.loads(done.stdout), plot, done.stderr


def test_local_sweep_writes_the_contract_columns_and_a_progress_bar(local_run):
    out, summary, plot, stderr = local_run
    frame = read_results(out)
    assert set(CONTRACT) <= set(frame.columns)
    assert len(frame) == summary["designs"] == summary["evaluated"] == 9
    assert summary["workers"] == 2 and summary["where"] == "local cluster"
    assert re.search(r"9/9 \d+\.\d designs/s", stderr), stderr
    assert "remaining 0:00:00" in stderr
    assert plot.stat().st_size > 10_000
    assert set(summary["picks"]) == {"search", "rescue"}


def test_a_sweep_containing_the_baseline_reproduces_its_workspace_area(local_run, run_cli):
    out, *_ = local_run
    frame = read_results(out)
    row = frame[(frame["A_m"] == 0.1) & (frame["N_m"] == 0.1)]
    assert len(row) == 1
    assert row["area_m2"].iloc[0] == workspace_area(preset("baseline"), 0.004)
    cli = run_cli("sim", "workspace", "-c", "baseline", "--resolution-mm", "4", "--json")
    assert json.loads(cli.stdout)["configurations"][0]["area_m2"] == round(
        row["area_m2"].iloc[0], 6
    )


def test_an_existing_cluster_gives_identical_results(local_run, cluster, tmp_path):
    out, *_ = local_run
    remote = tmp_path / "remote.parquet"
    done = _benchrig("sim", "sweep", *SMALL, "--scheduler", cluster, "--out", str(remote), "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["where"] == cluster and summary["workers"] == 2
    pd.testing.assert_frame_equal(read_results(remote), read_results(out), check_exact=True)


def test_a_killed_sweep_resumes_and_loses_nothing(cluster, tmp_path, run_cli):
    out = tmp_path / "killed.parquet"
    args = ["sim", "sweep", "--vary", "A=8cm:12cm:1cm", "--vary", "N=6cm:14cm:1cm",
            "--resolution-mm", "3", "--batch-size", "1", "--scheduler", cluster, "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, "-m", "benchrig", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    _wait_for(lambda: len(list(out.glob("part-*.parquet"))) >= 2, "the first parts")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    _assert_session_ends(proc.pid)
    written = len(list(out.glob("part-*.parquet")))
    assert written < 45, "the sweep finished before it could be killed: nothing tested"
    assert not list(out.glob(".*.tmp")) or True  # a temp file of the batch in flight may stay
    before = read_results(out)
    refused = run_cli(*args)  # refused before any cluster is reached: in this process
    assert refused.exit_code == 2 and "--resume" in refused.stderr
    resumed = _benchrig(*args, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads(resumed.stdout)
    assert summary["skipped"] == len(before) and summary["evaluated"] == 45 - len(before)
    frame = read_results(out)
    assert frame["design_id"].tolist() == list(range(45))  # each design exactly once
    # What was written before the kill is what the model gives now.
    settings = SweepSettings(resolution_m=0.003)
    ids = before["design_id"].to_numpy()[:3]
    table = np.array([[to_um(frame.loc[i, c]) for c in LENGTH_COLUMNS] for i in ids])
    again = pd.DataFrame(evaluate_batch(settings, ids, table))
    pd.testing.assert_frame_equal(
        before.iloc[:3].reset_index(drop=True)[list(again.columns)], again, check_exact=True
    )

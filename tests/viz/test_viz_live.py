"""The live sink: a real run on the simulated rig recorded live and rebuilt from its MCAP must
give the same recording; batching, reordering, overflow, failure and closing."""

from __future__ import annotations

import json
import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from vizkit import PASS_LOG, compare_recordings

from benchrig.record import BenchLog, open_log
from benchrig.runner import RunResult
from benchrig.viz import (
    RerunSink,
    RrdContents,
    ViewerError,
    ViewerTarget,
    paths,
    read_rrd,
    rebuild_from_log,
)
from benchrig.viz.live import THREAD_NAME
from benchrig.viz.translate import Translator


@dataclass(frozen=True)
class LiveRun:
    result: RunResult
    log: BenchLog
    live: RrdContents
    rebuilt: RrdContents
    sink: RerunSink


@pytest.fixture(scope="module")
def live_run(quick_pull_live, tmp_path_factory: pytest.TempPathFactory) -> LiveRun:
    """quick_pull on the built-in simulated rig with the live sink saving an .rrd (the session's
    run, ``quick_pull_live`` in tests/conftest.py), and its views rebuilt from its MCAP."""
    folder = tmp_path_factory.mktemp("live")
    result = quick_pull_live.run.result
    rebuild_from_log(result.log_path, save=folder / "rebuilt.rrd")
    return LiveRun(
        result,
        open_log(result.log_path),
        read_rrd(quick_pull_live.rrd),
        read_rrd(folder / "rebuilt.rrd"),
        quick_pull_live.sink,
    )


def test_live_and_rebuilt_recordings_hold_the_same_entities_and_values(live_run):
    assert live_run.result.outcome == "completed", live_run.result.reason
    assert live_run.rebuilt.entities == live_run.live.entities
    # The run's start and end reach the live view from the runner and the log from the
    # recorder, stamped microseconds apart: every other entity matches value for value.
    assert paths.LOG_RUN in live_run.live.entities
    assert (
        compare_recordings(live_run.live, live_run.rebuilt, skip=frozenset({paths.LOG_RUN})) == []
    )


def test_the_live_recording_holds_the_runs_samples(live_run):
    scale = live_run.log.table("/scale/sample")
    rows = live_run.live.rows(paths.SCALE_MEASURED, "Scalars:scalars")
    assert len(rows) == len(scale) > 10
    t, value = rows[3]
    assert t == scale["log_time_ns"].iloc[3] and value == [scale["force_n"].iloc[3]]
    feet = live_run.live.rows(paths.FOOT_MEASURED, "Points2D:positions")
    assert len(feet) > 500
    stats = live_run.sink.stats
    assert stats.closed and stats.error is None and stats.dropped == 0 and stats.late == 0
    assert stats.batches > 10  # really sent in many batches during the run
    assert stats.translated == stats.queued


def _replay_into(sink: RerunSink, bench_log: BenchLog, clock: list[int], shuffle: int) -> None:
    """Feed a log's messages (not CAN) to ``sink`` as a run would, slightly out of order:
    within each group of ``shuffle`` messages the order is reversed, and the sink's clock
    moves on so the worker cuts batches at arbitrary points."""
    messages: list[tuple[int, str, dict]] = []
    for topic in bench_log.topics:
        if topic.startswith("/can/"):
            continue
        frame = bench_log.table(topic)
        for t, message in zip(
            frame["log_time_ns"].tolist(), bench_log.messages(topic), strict=True
        ):
            if topic == "/protocol/geometry":  # as the runner writes it: nested lengths
                lengths = {
                    k[len("lengths_m.") :]: message.pop(k)
                    for k in list(message)
                    if k.startswith("lengths_m.")
                }
                message["lengths_m"] = lengths
            messages.append((t, topic, message))
    messages.sort(key=lambda m: m[0])
    for start in range(0, len(messages), shuffle):
        group = messages[start : start + shuffle]
        for t, topic, message in reversed(group):
            sink.write(topic, message, t)
        clock[0] = group[-1][0] + 1  # the newest stamp of the group is now "just written"
        if start % (shuffle * 40) == 0:
            time.sleep(0.003)


def test_out_of_order_writes_in_small_batches_give_the_rebuilt_recording(tmp_path, rebuilt):
    clock = [0]
    sink = RerunSink(
        ViewerTarget(save=tmp_path / "replayed.rrd"),
        plan=json.loads(rebuilt.log.attachments["plan.json"].data),
        flush_interval_s=0.001,
        reorder_window_s=0.05,
        clock=lambda: clock[0],
    )
    try:
        _replay_into(sink, rebuilt.log, clock, shuffle=7)
    finally:
        sink.close()
    assert sink.stats.batches > 5
    assert sink.stats.late == 0
    assert compare_recordings(read_rrd(tmp_path / "replayed.rrd"), rebuilt.rrd) == []


def test_windows_of_any_size_give_the_same_recording(tmp_path, rebuilt):
    small = tmp_path / "small.rrd"
    result = rebuild_from_log(rebuilt.log, save=small, window_s=0.07)  # 185 windows
    assert result.windows > 100
    assert compare_recordings(read_rrd(small), rebuilt.rrd) == []


def test_close_joins_the_thread_and_is_idempotent(tmp_path):
    sink = RerunSink(ViewerTarget(save=tmp_path / "a.rrd"))
    assert [t for t in threading.enumerate() if t.name == THREAD_NAME]
    sink.write("/scale/sample", {"force_n": 12.5, "stable": True}, 1_797_000_000_000_000_000)
    sink.close()
    sink.close()
    assert not [t for t in threading.enumerate() if t.name == THREAD_NAME and t.is_alive()]
    sink.write("/scale/sample", {"force_n": 99.0}, 1_797_000_000_100_000_000)  # ignored
    rows = read_rrd(tmp_path / "a.rrd").rows(paths.SCALE_MEASURED, "Scalars:scalars")
    assert rows == [(1_797_000_000_000_000_000, [12.5])]
    assert not list(tmp_path.glob(".*.partial"))


def test_the_file_appears_only_when_complete(tmp_path):
    target = tmp_path / "sub" / "run.rrd"
    with RerunSink(ViewerTarget(save=target)) as sink:
        sink.write("/scale/sample", {"force_n": 1.0}, 1_797_000_000_000_000_000)
        assert not target.exists()
        assert len(list(target.parent.glob(".run.rrd.*.partial"))) == 1
    assert target.exists()
    assert not list(target.parent.glob(".*.partial"))


def test_a_full_queue_drops_and_says_so_without_blocking(tmp_path, caplog):
    caplog.set_level(logging.WARNING, logger="benchrig.viz.live")
    sink = RerunSink(ViewerTarget(save=tmp_path / "q.rrd"), max_queued=10, flush_interval_s=5.0)
    try:
        started = time.perf_counter()
        for i in range(1000):
            sink.write("/motor/A/state", {"current_a": 0.1, "joint_angle_rad": 0.0}, i + 1)
        assert time.perf_counter() - started < 0.5
    finally:
        sink.close()
    assert sink.stats.dropped == 990
    assert sink.stats.translated == 10
    assert "dropping messages (first on /motor/A/state)" in caplog.text


def test_a_failing_translation_never_reaches_the_run_but_close_reports_it(tmp_path, monkeypatch):
    def broken(self, rec, batch):
        raise RuntimeError("boom")

    monkeypatch.setattr(Translator, "feed", broken)
    sink = RerunSink(ViewerTarget(save=tmp_path / "f.rrd"), flush_interval_s=0.005)
    sink.write("/scale/sample", {"force_n": 1.0}, 1)
    deadline = time.monotonic() + 5.0
    while sink.stats.error is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert sink.stats.error == "RuntimeError: boom"
    sink.write("/scale/sample", {"force_n": 2.0}, 2)  # ignored, does not raise
    with pytest.raises(ViewerError, match="live Rerun view failed: boom"):
        sink.close()
    sink.close()  # the second close does nothing
    assert not [t for t in threading.enumerate() if t.name == THREAD_NAME and t.is_alive()]


def test_write_copies_the_message(tmp_path):
    sink = RerunSink(ViewerTarget(save=tmp_path / "c.rrd"))
    message: dict[str, Any] = {
        "configuration": "baseline",
        "lengths_m": {"A": 0.1, "B": 0.2, "C": 0.2, "D": 0.1, "E": 0.05, "N": 0.1},
    }
    sink.write("/protocol/geometry", message, 1_797_000_000_000_000_000)
    message["lengths_m"]["N"] = 0.5  # the caller reuses its dict
    state = {"current_a": 1.0, "joint_angle_rad": 0.0}
    sink.write("/motor/A/state", state, 1_797_000_000_000_000_001)
    state["current_a"] = 7.0
    sink.close()
    contents = read_rrd(tmp_path / "c.rrd")
    assert contents.rows(paths.motor("A", "current/reported"), "Scalars:scalars")[0][1] == [1.0]
    fmt = contents.rows(paths.WORKSPACE_MAP, "Transform3D:translation")[0][1][0]
    assert fmt[0] == pytest.approx(-0.2505, abs=1e-6)  # the 0.1 m ground link's grid, not 0.5


def test_the_recording_rebuilt_from_the_fixture_equals_one_replayed_live(rebuilt):
    # Sanity of the helpers above: the comparison really looks at values.
    other = read_rrd(rebuilt.path)
    rows = other.temporal[paths.SCALE_MEASURED]["Scalars:scalars"]
    rows[0] = (rows[0][0], [rows[0][1][0] + 1.0])
    assert compare_recordings(other, rebuilt.rrd) == [
        f"{paths.SCALE_MEASURED} Scalars:scalars: temporal rows differ"
    ]
    assert np.isfinite(rebuilt.rrd.rows(paths.SCALE_MEASURED, "Scalars:scalars")[0][1][0])
    assert Path(PASS_LOG).exists()

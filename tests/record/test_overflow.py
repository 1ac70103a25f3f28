"""A full recorder queue drops the newest messages, and says so everywhere: never silently."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterator

import pytest
from recordkit import frame

from benchrig.record import Recorder, describe, open_log

BURST = 5000
QUEUE = 8


@pytest.fixture
def gil_held() -> Iterator[None]:
    """A long switch interval: the writer thread cannot run during the burst, so the tiny
    queue overflows deterministically."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(5.0)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)


AFTER = 5  # fewer than QUEUE: they all fit once the writer has drained


def _overflowing_run(path, caplog) -> Recorder:
    """A burst into a tiny queue, then a pause (the writer drains) and a few frames more."""
    rec = Recorder(path, queue_size=QUEUE)
    with caplog.at_level(logging.WARNING, logger="benchrig.record.recorder"):
        for i in range(BURST):
            rec.write_can(frame(i), "tx", "can0")
        time.sleep(0.1)
        for i in range(BURST, BURST + AFTER):
            rec.write_can(frame(i), "tx", "can0")
        rec.close("completed", "burst")
    return rec


def test_dropped_messages_are_counted_exactly(tmp_path, caplog, gil_held) -> None:
    rec = _overflowing_run(tmp_path / "full.mcap", caplog)
    stats = rec.stats
    assert stats.dropped_total > 0
    assert stats.written["/can/tx"] + stats.dropped["/can/tx"] == BURST + AFTER
    assert stats.queue_high_water >= QUEUE


def test_drops_are_logged_and_recorded_in_the_log(tmp_path, caplog, gil_held) -> None:
    path = tmp_path / "full.mcap"
    rec = _overflowing_run(path, caplog)
    dropped = rec.stats.dropped_total
    assert any("dropped" in r.getMessage() and r.levelno == logging.WARNING for r in caplog.records)
    log = open_log(path)
    events = log.messages("/run/event")
    recorder_events = [e for e in events if e["source"] == "recorder"]
    assert recorder_events and all(e["level"] == "warning" for e in recorder_events)
    assert sum(e["count"] for e in recorder_events) == dropped
    assert log.metadata["benchrig.recorder"]["dropped_total"] == str(dropped)
    assert log.integrity.dropped_by_recorder == dropped
    # Each dropped frame spent its sequence number: the reader sees where the holes are.
    assert log.integrity.missing_messages == {"/can/tx": dropped}
    table = log.tables["/can/tx"]
    assert len(table) == BURST + AFTER - dropped
    assert table["data_hex"].iloc[-1] == (BURST + AFTER - 1).to_bytes(8, "little").hex()
    kinds = [p["kind"] for p in describe(log)["problems"]]
    assert "dropped" in kinds and "missing" in kinds
    assert not log.integrity.ok


def test_a_queue_that_keeps_up_drops_nothing(tmp_path) -> None:
    path = tmp_path / "calm.mcap"
    rec = Recorder(path, queue_size=BURST + 10)
    for i in range(BURST):
        rec.write_can(frame(i), "tx", "can0")
    rec.close("completed", "calm")
    assert rec.stats.dropped_total == 0
    log = open_log(path)
    assert "/run/event" not in log.channels
    assert log.integrity.dropped_by_recorder == 0
    assert log.integrity.missing_messages == {}

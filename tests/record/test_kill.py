"""A recording process killed with SIGKILL leaves a log that opens, exports and recovers, with
every message older than 0.5 s before the kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

from benchrig.record import export, open_log, recover

CHILD = textwrap.dedent(
    """
    import sys, threading, time
    import can
    from benchrig.record import Recorder

    rec = Recorder(sys.argv[1])
    rec.start({"benchrig": {"rig_name": "kill-test", "simulated": "true"}},
              [("rig.yaml", "application/yaml", b"rig: kill-test\\n")])

    def states():
        i = 0
        while True:
            rec.write("/motor/A/state", {"motor_id": 104, "position_rad": float(i),
                                         "velocity_rad_s": 0.0, "current_a": 0.0,
                                         "torque_nm": 0.0})
            i += 1
            time.sleep(0.002)

    threading.Thread(target=states, daemon=True).start()
    print("recording", flush=True)
    i, due = 0, time.perf_counter()
    while True:  # CAN frames at 4 kHz until killed, each carrying its own number
        rec.write_can(can.Message(arbitration_id=0x2968, data=i.to_bytes(8, "little")),
                      "rx", "can0")
        i += 1
        if i % 20 == 0:
            due += 20 / 4000
            time.sleep(max(0.0, due - time.perf_counter()))
    """
)


@pytest.fixture(scope="module")
def killed_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    """The log of a recorder killed mid-run, and the kill time (ns since the epoch)."""
    folder = tmp_path_factory.mktemp("kill")
    script = folder / "child.py"
    script.write_text(CHILD)
    path = folder / "killed.mcap"
    child = subprocess.Popen(
        [sys.executable, str(script), str(path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == b"recording", child.stderr
        time.sleep(1.5)
        killed_ns = time.time_ns()
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.communicate(timeout=30)
    return path, killed_ns


def _numbers(table: pd.DataFrame) -> np.ndarray:
    return np.array([int.from_bytes(bytes.fromhex(h), "little") for h in table["data_hex"]])


def test_the_killed_log_holds_everything_older_than_half_a_second(killed_log) -> None:
    path, killed_ns = killed_log
    log = open_log(path)
    assert log.integrity.truncated and not log.integrity.finished
    frames = log.tables["/can/rx"]
    numbers = _numbers(frames)
    # Frames are numbered in write order: a contiguous run from 0 means none is missing ...
    assert numbers.tolist() == list(range(len(numbers)))
    # ... and the last one is recent enough that every older frame is among them.
    assert frames["log_time_ns"].iloc[-1] >= killed_ns - 500_000_000
    assert len(numbers) > 3000  # about 1.5 s at 4 kHz
    states = log.tables["/motor/A/state"]
    assert states["position_rad"].tolist() == [float(i) for i in range(len(states))]
    assert states["log_time_ns"].iloc[-1] >= killed_ns - 500_000_000
    assert log.attachments["rig.yaml"].data == b"rig: kill-test\n"
    assert log.metadata["benchrig"]["rig_name"] == "kill-test"


def test_the_killed_log_says_what_it_lost(killed_log) -> None:
    path, _ = killed_log
    integrity = open_log(path).integrity
    assert integrity.last_complete_chunk_end_ns is not None
    assert integrity.readable_bytes + integrity.unreadable_bytes == path.stat().st_size
    text = " ".join(integrity.describe())
    assert "cut short" in text and "complete up to" in text
    assert not integrity.missing_messages  # nothing missing inside what was written


def test_the_killed_log_replays_and_exports(killed_log, tmp_path, run_cli) -> None:
    path, _ = killed_log
    result = run_cli("replay", str(path), "--json")
    assert result.exit_code == 0, result.stderr
    story = json.loads(result.stdout)
    kinds = {problem["kind"] for problem in story["problems"]}
    assert {"truncated", "not_ended"} <= kinds
    assert story["run"]["rig"] == "kill-test" and story["run"]["outcome"] is None
    manifest = export(open_log(path), "parquet", tmp_path / "tables")
    rows = {t["topic"]: t["rows"] for t in manifest["tables"]}
    exported = pd.read_parquet(tmp_path / "tables" / "can.rx.parquet")
    assert len(exported) == rows["/can/rx"] == len(open_log(path).tables["/can/rx"])
    assert manifest["integrity"]["truncated"] is True


def test_recover_writes_a_finished_copy_the_stock_reader_opens(killed_log, tmp_path) -> None:
    path, _ = killed_log
    cut = open_log(path)
    out = tmp_path / "recovered.mcap"
    report = recover(path, out)
    assert report.messages == cut.message_count
    assert not report.source_finished and not report.lossless
    with out.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == cut.message_count
        assert len(summary.chunk_indexes) >= 1
        assert sum(1 for _ in reader.iter_messages()) == cut.message_count
    fixed = open_log(out)
    assert fixed.integrity.finished and fixed.integrity.data_crc_checked
    assert fixed.metadata["benchrig.recovery"]["source_finished"] == "false"
    assert fixed.attachments["rig.yaml"].data == cut.attachments["rig.yaml"].data
    assert _numbers(fixed.tables["/can/rx"]).tolist() == _numbers(cut.tables["/can/rx"]).tolist()
    with pytest.raises(Exception, match="exists already"):
        recover(path, out)


FULL_DISK_CHILD = textwrap.dedent(
    """
    import json, resource, signal, sys, time
    import can
    from benchrig.record import Recorder

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes past the limit fail with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))
    rec = Recorder(sys.argv[1], flush_interval_s=0.05)
    rec.start({"benchrig": {"rig_name": "full-disk"}}, [])
    for i in range(40_000):
        rec.write_can(can.Message(arbitration_id=1, data=i.to_bytes(8, "little")), "tx", "can0")
        if i % 500 == 0:
            time.sleep(0.01)
    failed_during_run = rec.error is not None
    try:
        rec.close("completed", "")
        raised = None
    except OSError as err:
        raised = type(err).__name__
    stats = rec.stats
    print(json.dumps({"raised": raised, "failed_during_run": failed_during_run,
                      "written": stats.written.get("/can/tx", 0),
                      "dropped": stats.dropped.get("/can/tx", 0), "error": stats.error}))
    """
)


def test_a_full_disk_is_reported_and_leaves_a_readable_log(tmp_path) -> None:
    script = tmp_path / "full.py"
    script.write_text(FULL_DISK_CHILD)
    path = tmp_path / "full.mcap"
    done = subprocess.run(
        [sys.executable, str(script), str(path)], capture_output=True, timeout=60, check=True
    )
    result = json.loads(done.stdout)
    assert result["failed_during_run"] and result["raised"] == "OSError"
    assert "File too large" in result["error"]
    # Everything after the last good flush is counted as dropped, not lost silently ...
    assert result["dropped"] > 0
    assert result["written"] + result["dropped"] == 40_000
    assert b"the log stops here" in done.stderr
    log = open_log(path)
    assert log.integrity.truncated
    frames = log.tables["/can/tx"]
    numbers = [int.from_bytes(bytes.fromhex(h), "little") for h in frames["data_hex"]]
    assert numbers == list(range(len(numbers))) and numbers
    assert len(numbers) == result["written"]  # ... and "written" is what the log holds
    assert path.stat().st_size <= 60_000

"""Benchmarks of benchrig.record: recorder throughput against a bare mcap Writer, and reading.

Figures (printed by ``python benchmarks/run.py --only record``):
- ``recorder_msgs_per_s``: CAN frames through ``Recorder.write_can`` (producer thread to file
  closed; CDR payloads), against ``bare_writer_msgs_per_s``: ``mcap.writer.Writer.add_message``
  fed the same frames pre-encoded the same way, same compression and CRCs;
  ``recorder_vs_bare_ratio`` (target >= 0.8); ``recorder_json_msgs_per_s``: the recorder with
  ``encoding="json"`` (how every log was written before the CDR topics).
- ``sustained_*``: a producer paced at 50,000 frames/s: dropped messages must be 0.
- ``read_msgs_per_s``: ``open_log`` plus every table (typed DataFrames) of a 1M-message log
  with the message mix of a twin run (``pull_force``: half CAN frames, a quarter motor states,
  a quarter motor commands), target >= 2M messages/s; against python-mcap's own
  ``iter_messages`` over the same file without decoding (``iter_raw_msgs_per_s``,
  ``read_vs_iter_raw_ratio``, target >= 5). The same messages written as JSON (the log format
  before the CDR topics, still read): ``read_json_log_msgs_per_s``, ``read_vs_json_log_ratio``,
  and python-mcap with a ``json.loads`` per message over that log (``iter_json_msgs_per_s``).
- Bounded memory: a fresh process opens the same log and reads its motor states (as a report
  of a long log does) with 32 MB of decompressed chunks at most (``bounded_read_peak_rss_mb``,
  peak RSS above its imports; the chunks let go are decompressed again) against a budget
  holding the whole log decompressed, as every open did before (``whole_read_peak_rss_mb``;
  ``decompressed_mb``), and both times.
- The recorder and the bare writer run alternately, three times each (one with ``--quick``);
  the ratio is the median of the three pairs' ratios (the machine is shared and noisy).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import can
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from benchrig.record import Recorder, cdr, open_log, schemas


def _frames(count: int) -> list[can.Message]:
    """V3 replies of motors 1 and 2 with varied payloads, as the recorder sees them."""
    return [
        can.Message(
            arbitration_id=0x2900 | (1 + i % 2),
            is_extended_id=True,
            data=(i * 2654435761 % (1 << 64)).to_bytes(8, "little"),
            timestamp=1.7e9 + i * 1.25e-4,
        )
        for i in range(count)
    ]


def _recorder_rate(
    path: Path, frames: list[can.Message], total: int, encoding: str = "cdr"
) -> dict[str, float]:
    recorder = Recorder(path, queue_size=total + 16, overwrite=True, encoding=encoding)  # type: ignore[arg-type]
    recorder.start({"benchrig": {"rig_name": "bench"}}, [])
    write = recorder.write_can
    count = len(frames)
    started = time.perf_counter()
    for i in range(total):
        write(frames[i % count], "rx", "can0")
    produced = time.perf_counter()
    recorder.close("completed", "benchmark")
    finished = time.perf_counter()
    stats = recorder.stats
    assert stats.dropped_total == 0, stats
    return {
        "recorder_msgs_per_s": total / (finished - started),
        "recorder_producer_us_per_msg": (produced - started) / total * 1e6,
        "recorder_bytes_per_msg": path.stat().st_size / total,
    }


def _bare_rate(frames: list[can.Message], total: int) -> float:
    payloads = [
        cdr.encode_can_cdr(
            "can0",
            f.arbitration_id,
            f.is_extended_id,
            f.dlc,
            bytes(f.data),
            False,
            False,
            f.timestamp,
        )
        for f in frames
    ]
    count = len(payloads)
    with tempfile.TemporaryFile() as out:
        writer = Writer(out, compression=CompressionType.ZSTD, enable_data_crcs=True)
        writer.start()
        binary = schemas.CDR_SCHEMAS["benchrig/msg/CanFrame"]
        schema = writer.register_schema(binary.name, cdr.SCHEMA_ENCODING, binary.data)
        channel = writer.register_channel(schemas.CAN_RX, cdr.MESSAGE_ENCODING, schema)
        add = writer.add_message
        base = time.time_ns()
        started = time.perf_counter()
        for i in range(total):
            stamp = base + i
            add(channel, stamp, payloads[i % count], stamp, i)
        writer.finish()
        return total / (time.perf_counter() - started)


def _sustained(
    path: Path, frames: list[can.Message], rate_hz: float, duration_s: float
) -> dict[str, Any]:
    """A producer thread paced at ``rate_hz`` (in bursts of 100 frames, like a busy loop)."""
    recorder = Recorder(path, overwrite=True)
    recorder.start({"benchrig": {"rig_name": "bench"}}, [])
    total = int(rate_hz * duration_s)
    burst = 100

    def produce() -> None:
        started = time.perf_counter()
        for i in range(0, total, burst):
            for j in range(i, min(i + burst, total)):
                recorder.write_can(frames[j % len(frames)], "tx", "can0")
            delay = started + (i + burst) / rate_hz - time.perf_counter()
            if delay > 0:
                time.sleep(delay)

    thread = threading.Thread(target=produce)
    started = time.perf_counter()
    thread.start()
    thread.join()
    achieved = total / (time.perf_counter() - started)
    recorder.close("completed", "benchmark")
    stats = recorder.stats
    return {
        "sustained_target_msgs_per_s": rate_hz,
        "sustained_achieved_msgs_per_s": round(achieved),
        "sustained_dropped": stats.dropped_total,
        "sustained_queue_high_water": stats.queue_high_water,
    }


def _mixed_log(path: Path, frames: list[can.Message], total: int, encoding: str = "cdr") -> None:
    """A run-like log in the mix of a twin run: per control cycle a command frame out, its
    reply in, the command and the decoded state (two motors)."""
    recorder = Recorder(path, queue_size=total + 16, overwrite=True, encoding=encoding)  # type: ignore[arg-type]
    recorder.start({"benchrig": {"rig_name": "bench"}}, [])
    base = time.time_ns()
    state = {
        "motor_id": 1,
        "position_rad": 0.0,
        "velocity_rad_s": 0.1,
        "current_a": 1.5,
        "torque_nm": 0.2,
        "temperature_c": 31.0,
        "error": 0,
        "error_name": "none",
        "joint_angle_rad": 0.3,
    }
    command = {
        "motor_id": 1,
        "kind": "mit",
        "position_rad": 0.0,
        "velocity_rad_s": 0.0,
        "kp": 20.0,
        "kd": 0.5,
        "torque_nm": 0.1,
        "current_a": None,
    }
    for i in range(total):
        stamp = base + i * 10_000
        motor = "A" if i % 8 < 4 else "D"
        if i % 4 == 0:
            command["position_rad"] = i * 1e-4
            recorder.write(f"/motor/{motor}/command", command, stamp)
        elif i % 4 == 3:
            state["position_rad"] = i * 1e-4
            recorder.write(f"/motor/{motor}/state", state, stamp)
        else:
            recorder.write_can(frames[i % len(frames)], "rx" if i % 4 == 2 else "tx", "can0", stamp)
    recorder.close("completed", "benchmark")


def _read_rate(path: Path) -> tuple[float, int]:
    started = time.perf_counter()
    log = open_log(path)
    rows = sum(len(log.table(topic)) for topic in log.topics)
    return rows / (time.perf_counter() - started), rows


def _iter_json_rate(path: Path) -> float:
    started = time.perf_counter()
    rows = 0
    with path.open("rb") as stream:
        for _, _, message in make_reader(stream).iter_messages():
            json.loads(message.data)
            rows += 1
    return rows / (time.perf_counter() - started)


def _iter_raw_rate(path: Path) -> float:
    """python-mcap's own reader over the file, every message, no decoding."""
    started = time.perf_counter()
    rows = 0
    with path.open("rb") as stream:
        for _ in make_reader(stream).iter_messages():
            rows += 1
    return rows / (time.perf_counter() - started)


# VmHWM, not ru_maxrss: the latter keeps the high-water mark of the process before its exec
# (the benchmark's own, with a million-message log in it).
_MEMORY_PROBE = """
import sys, time
from benchrig.record import open_log
import benchrig.record.tables, pandas  # pyarrow and pandas: imports are not the reading
def hwm_kb():
    with open("/proc/self/status") as status:
        return next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
base = hwm_kb()
started = time.perf_counter()
log = open_log(sys.argv[1], cache_bytes=int(sys.argv[2]))
rows = len(log.table("/motor/A/state"))
elapsed = time.perf_counter() - started
print(base, hwm_kb(), elapsed, rows, log.scan.cache.held_bytes, log.scan.cache.decompressed)
"""


def _memory_probe(path: Path, cache_bytes: int) -> dict[str, float]:
    """A fresh process opens the log with ``cache_bytes`` of decompressed chunks at most and
    reads one motor's states (an eighth of the messages, as a report reads a long log): its
    peak RSS above the interpreter with its imports, and the time."""
    done = subprocess.run(
        [sys.executable, "-c", _MEMORY_PROBE, str(path), str(cache_bytes)],
        capture_output=True,
        text=True,
        check=True,
    )
    base_kb, peak_kb, elapsed, rows, held, again = done.stdout.split()
    return {
        "peak_rss_mb": round((int(peak_kb) - int(base_kb)) / 1024, 1),
        "s": round(float(elapsed), 3),
        "rows": int(rows),
        "held_mb": round(int(held) / 2**20, 1),
        "chunks_decompressed_again": int(again),
    }


def _bounded(path: Path) -> dict[str, Any]:
    """Reading in bounded memory: a 32 MB chunk budget against one that holds the whole log
    decompressed (what every open did before)."""
    size = sum(chunk.uncompressed_bytes for chunk in open_log(path).scan.chunks)
    bounded = _memory_probe(path, 32 << 20)
    whole = _memory_probe(path, 4 * size)
    return {
        "decompressed_mb": round(size / 2**20, 1),
        "bounded_read_peak_rss_mb": bounded["peak_rss_mb"],
        "bounded_read_s": bounded["s"],
        "bounded_chunks_decompressed_again": bounded["chunks_decompressed_again"],
        "whole_read_peak_rss_mb": whole["peak_rss_mb"],
        "whole_read_s": whole["s"],
        "bounded_vs_whole_rss_ratio": round(bounded["peak_rss_mb"] / whole["peak_rss_mb"], 3),
        "bounded_vs_whole_time_ratio": round(bounded["s"] / whole["s"], 3),
    }


def run(quick: bool = False) -> dict[str, Any]:
    """Measure and return the figures (see the module docstring)."""
    write_total = 60_000 if quick else 300_000
    read_total = 100_000 if quick else 1_000_000
    frames = _frames(4096)
    figures: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        pairs = []
        for _ in range(1 if quick else 3):
            bare_rate = _bare_rate(frames, write_total)
            pairs.append((_recorder_rate(root / "write.mcap", frames, write_total), bare_rate))
        rec = max((r for r, _ in pairs), key=lambda r: r["recorder_msgs_per_s"])
        ratios = sorted(r["recorder_msgs_per_s"] / b for r, b in pairs)
        figures["recorder_msgs_per_s"] = round(rec["recorder_msgs_per_s"])
        figures["bare_writer_msgs_per_s"] = round(max(b for _, b in pairs))
        figures["recorder_vs_bare_ratio"] = round(ratios[len(ratios) // 2], 3)
        figures["recorder_producer_us_per_msg"] = round(rec["recorder_producer_us_per_msg"], 3)
        figures["recorder_bytes_per_msg"] = round(rec["recorder_bytes_per_msg"], 1)
        as_json = _recorder_rate(root / "write_json.mcap", frames, write_total, "json")
        figures["recorder_json_msgs_per_s"] = round(as_json["recorder_msgs_per_s"])
        figures["recorder_json_bytes_per_msg"] = round(as_json["recorder_bytes_per_msg"], 1)
        figures.update(_sustained(root / "sustained.mcap", frames, 50_000.0, 1.0 if quick else 3.0))

        mixed = root / "mixed.mcap"
        _mixed_log(mixed, frames, read_total)
        legacy = root / "mixed_json.mcap"
        _mixed_log(legacy, frames, read_total, "json")
        read, rows = max(_read_rate(mixed) for _ in range(3))
        read_json, json_rows = max(_read_rate(legacy) for _ in range(3))
        assert json_rows == rows, (json_rows, rows)
        raw = _iter_raw_rate(mixed)
        baseline = _iter_json_rate(legacy)
        figures["read_messages"] = rows
        figures["read_file_mb"] = round(os.path.getsize(mixed) / 1e6, 2)
        figures["read_msgs_per_s"] = round(read)
        figures["iter_raw_msgs_per_s"] = round(raw)
        figures["read_vs_iter_raw_ratio"] = round(read / raw, 2)
        figures["read_json_log_file_mb"] = round(os.path.getsize(legacy) / 1e6, 2)
        figures["read_json_log_msgs_per_s"] = round(read_json)
        figures["read_vs_json_log_ratio"] = round(read / read_json, 2)
        figures["iter_json_msgs_per_s"] = round(baseline)
        figures["read_vs_iter_json_ratio"] = round(read / baseline, 2)
        figures.update(_bounded(mixed))
    return figures


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key}: {value}")

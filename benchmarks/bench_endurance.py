"""Endurance: a long hold on both motors at the rig's rate, on the twin, watched from inside.

``benchmarks/protocols/endurance_hold.yaml`` holds both motors for 10 minutes (``--quick``: 30 s)
while a sampler thread reads, once a second, this process's resident memory and the run
recorder's queue. Figures (``python benchmarks/run.py --only endurance``):
- ``rss_growth_ratio``: resident memory at the end over its value once the warm-up is over
  (the first minute; ``--quick``: the first 10 s), minus one (target <= 0.05);
  ``rss_second_half_growth_ratio`` the same over the second half of the run, and
  ``rss_slope_mb_per_h`` from a least-squares line through the second half's samples;
- ``dropped`` (messages the recorder could not take; target 0), ``queue_max`` (sampled) and
  ``queue_high_water`` (the recorder's own count);
- ``log_ok``: the log opens, finished, nothing missing; its messages, bytes and rate;
- ``replay_s``, ``export_parquet_s``, ``report_s``: each whole CLI command on the log;
- ``projected_8h_*``: the same figures extrapolated linearly to an 8-hour hold (messages and
  bytes scale with time; the commands' times with the messages they read; memory with the
  fitted slope).
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from clitime import command_s

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import open_log
from benchrig.runner import RunOptions, run_plan

HERE = Path(__file__).resolve().parent
PROTOCOL = HERE / "protocols" / "endurance_hold.yaml"
EIGHT_HOURS_S = 8 * 3600.0


def _rss_bytes() -> int:
    """This process's resident set size (Linux /proc; psutil elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:  # pragma: no cover - not Linux
        import psutil

        return int(psutil.Process().memory_info().rss)


def _run_recorder() -> Any | None:
    """The run's Recorder, found through its writer thread (the runner keeps it private)."""
    for thread in threading.enumerate():
        target = getattr(thread, "_target", None)
        if thread.name == "benchrig-recorder" and target is not None:
            return getattr(target, "__self__", None)
    return None


class _Sampler(threading.Thread):
    """Once per ``period_s``: seconds since start, RSS, recorder queue length and drops."""

    def __init__(self, period_s: float = 1.0) -> None:
        super().__init__(name="endurance-sampler", daemon=True)
        self.period_s = period_s
        self.samples: list[tuple[float, int, int, int]] = []
        self.stop = threading.Event()
        self.started_at = time.monotonic()

    def run(self) -> None:
        while not self.stop.wait(self.period_s):
            recorder = _run_recorder()
            stats = recorder.stats if recorder is not None else None
            self.samples.append(
                (
                    time.monotonic() - self.started_at,
                    _rss_bytes(),
                    stats.queued if stats is not None else -1,
                    stats.dropped_total if stats is not None else -1,
                )
            )


def _memory(samples: list[tuple[float, int, int, int]], warm_s: float) -> dict[str, Any]:
    """Growth after the warm-up, and over the second half of the run alone (the twins keep
    their last 100,000 frames each: at 500 Hz that history fills in the first 200 s)."""
    times = np.array([s[0] for s in samples])
    rss = np.array([s[1] for s in samples], dtype=float)
    after = times >= warm_s
    late = times >= times[-1] / 2 if len(times) else after
    if after.sum() < 2 or late.sum() < 2:
        return {"rss_growth_ratio": None, "rss_slope_mb_per_h": None}
    base = rss[after][0]
    slope = np.polyfit(times[late], rss[late], 1)[0]  # bytes per second, second half
    return {
        "rss_start_mb": round(rss[0] / 1e6, 1),
        "rss_after_warmup_mb": round(base / 1e6, 1),
        "rss_end_mb": round(rss[-1] / 1e6, 1),
        "rss_max_mb": round(rss.max() / 1e6, 1),
        "rss_growth_ratio": round(rss[-1] / base - 1.0, 4),
        "rss_second_half_growth_ratio": round(rss[-1] / rss[late][0] - 1.0, 4),
        "rss_slope_mb_per_h": round(slope * 3600 / 1e6, 2),
        "rss_projected_8h_mb": round((rss[-1] + slope * (EIGHT_HOURS_S - times[-1])) / 1e6, 1),
    }


def run(quick: bool = False) -> dict[str, Any]:
    hold = "30 s" if quick else "10 min"
    warm_s = 10.0 if quick else 60.0
    figures: dict[str, Any] = {"hold": hold, "warmup_s": warm_s}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        protocol_path = folder / "endurance_hold.yaml"
        protocol_path.write_text(PROTOCOL.read_text().replace("HOLD", hold))
        protocol, rig = load_protocol(protocol_path), load_rig(None)
        plan = make_plan(protocol, rig)
        sampler = _Sampler()
        sampler.start()
        started = time.perf_counter()
        result = run_plan(
            plan, protocol, rig, lambda text, action: "yes", RunOptions(out_dir=folder / "runs")
        )
        run_s = time.perf_counter() - started
        sampler.stop.set()
        sampler.join()
        figures["run_s"] = round(run_s, 1)
        figures["outcome"] = result.outcome
        figures.update(_memory(sampler.samples, warm_s))
        queues = [s[2] for s in sampler.samples if s[2] >= 0]
        figures["queue_max"] = max(queues, default=None)
        figures["queue_samples"] = len(queues)

        log = open_log(result.log_path)
        recorder_meta = log.metadata.get("benchrig.recorder", {})
        figures["dropped"] = int(recorder_meta.get("dropped_total", "-1"))
        figures["queue_high_water"] = int(recorder_meta.get("queue_high_water", "-1"))
        figures["log_ok"] = log.integrity.ok
        figures["log_messages"] = log.message_count
        figures["log_mb"] = round(result.log_path.stat().st_size / 1e6, 2)
        figures["log_duration_s"] = round(log.duration_s, 1)
        figures["log_msgs_per_s"] = round(log.message_count / max(log.duration_s, 1e-9))
        del log

        path = str(result.log_path)
        figures["replay_s"] = round(command_s("replay", path, "--json"), 2)
        figures["export_parquet_s"] = round(
            command_s("export", path, "--to", "parquet", str(folder / "parquet")), 2
        )
        figures["report_s"] = round(
            command_s("report", path, "--out", str(folder / "rep"), check=False), 2
        )

    scale = EIGHT_HOURS_S / max(figures["log_duration_s"], 1e-9)
    figures["projected_8h_messages"] = round(figures["log_messages"] * scale)
    figures["projected_8h_log_gb"] = round(figures["log_mb"] * scale / 1e3, 2)
    for key in ("replay_s", "export_parquet_s", "report_s"):
        figures[f"projected_8h_{key}"] = round(figures[key] * scale, 0)
    return figures


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key}: {value}")

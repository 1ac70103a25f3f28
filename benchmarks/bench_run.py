"""``benchrig run`` as an operator sees it: start-up, the plan's estimate, the end of the run.

One whole ``benchrig run protocols/pull_force.yaml --yes`` on the simulated rig (``--quick``:
``fixtures/protocols/quick_pull.yaml``), its output read line by line as it is printed
(unbuffered) and its log read afterwards. The log's times are the host's clock, the same one as
the process start here. Figures (``python benchmarks/run.py --only run``):
- ``first_frame_s``: process start to the first CAN frame sent (the log's first ``/can/tx``),
  target <= 1.5 s, with the protocol's stances already cached (a ``run --dry-run`` of it just
  before, in an empty cache folder, as ``validate`` or an earlier run leaves them); beside it
  ``plan_printed_s`` (the plan line: loading and planning done) and ``recording_s`` (the rig
  open, just before the first frame); ``plan_printed_cold_s`` the dry run's plan line (the
  stance searches done) and ``first_frame_cold_s`` the first frame with them (warm figure plus
  the cold plan's extra time); ``plan_printed_cold_one_core_s`` a cold dry run pinned to one
  core just before (its serial path: no stance searched ahead in a child, as on a machine
  with no core free), ``load_before`` the 1-minute load average then;
- ``plan_estimate_s`` (the plan's ``estimated_duration_s``, as ``benchrig validate`` shows it)
  against ``run_span_s`` (first step start to last step end in the log): ``estimate_error_ratio``
  (estimate / span - 1, target within +-0.05), and per step kind the estimate and the time
  taken (``steps``);
- ``summary_after_last_frame_s``: the last CAN frame to the report summary's first line
  (printed once the verdicts are known, before the report's files are drawn), target <= 1.5 s;
  ``report_line_after_last_frame_s`` to its ``report:`` line (the files written);
  ``exit_after_summary_s``;
- ``wall_s`` and ``wall_vs_estimate_ratio`` (target within 10 %).
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from clitime import benchrig_command, one_core

from benchrig.record import open_log

ROOT = Path(__file__).resolve().parents[1]


def _timed_lines(
    args: list[str], cache: Path, on_one_core: bool = False
) -> tuple[int, list[tuple[float, str]], float, int]:
    """Run ``benchrig ARGS`` unbuffered (stances cached in ``cache``; ``on_one_core``: pinned to
    one core); its start (ns since the epoch), each output line with the seconds since the
    start it was read at, the wall time, and the exit code."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONUNBUFFERED"] = "1"
    env["BENCHRIG_CACHE_DIR"] = str(cache)
    started_ns = time.time_ns()
    started = time.perf_counter()
    with one_core(on_one_core):
        proc = subprocess.Popen(
            [*benchrig_command(), *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env
        )
    assert proc.stdout is not None
    lines = [(time.perf_counter() - started, raw.decode(errors="replace")) for raw in proc.stdout]
    code = proc.wait()
    return started_ns, lines, time.perf_counter() - started, code


def _first(lines: list[tuple[float, str]], prefix: str) -> float | None:
    return next((t for t, line in lines if line.lstrip().startswith(prefix)), None)


def _after(lines: list[tuple[float, str]], prefix: str) -> float | None:
    """When the line after the first one starting with ``prefix`` was printed."""
    found = [i for i, (_, line) in enumerate(lines) if line.lstrip().startswith(prefix)]
    if not found or found[0] + 1 >= len(lines):
        return None
    return lines[found[0] + 1][0]


def _steps(log: Any, plan: dict[str, Any]) -> tuple[float, dict[str, dict[str, float]]]:
    """The run's span (first step start to last step end) and, per step kind, estimated and
    measured seconds."""
    steps = log.table("/protocol/step")
    start = steps[steps["event"] == "start"].set_index("index")["log_time_ns"]
    end = steps[steps["event"] == "end"].set_index("index")["log_time_ns"]
    kinds: dict[str, dict[str, float]] = collections.defaultdict(
        lambda: {"count": 0, "estimate_s": 0.0, "taken_s": 0.0}
    )
    for step in plan["steps"]:
        i = step["index"]
        if i not in start.index or i not in end.index:
            continue
        row = kinds[step["kind"]]
        row["count"] += 1
        row["estimate_s"] += step["duration_s"]
        row["taken_s"] += (end[i] - start[i]) / 1e9
    span = (end.max() - start.min()) / 1e9
    rounded = {k: {f: round(v, 3) for f, v in row.items()} for k, row in kinds.items()}
    return float(span), rounded


def run(quick: bool = False) -> dict[str, Any]:
    name = "fixtures/protocols/quick_pull.yaml" if quick else "protocols/pull_force.yaml"
    protocol = ROOT / name
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        cache = out / "cache"  # empty: the dry run plans cold, the run after it warm
        load_before = os.getloadavg()[0]
        _, serial, _, _ = _timed_lines(["run", str(protocol), "--dry-run"], out / "c1", True)
        _, dry, _, _ = _timed_lines(["run", str(protocol), "--dry-run"], cache)
        started_ns, lines, wall_s, code = _timed_lines(
            ["run", str(protocol), "--yes", "--out", str(out / "runs")], cache
        )
        logs = list(out.glob("runs/*/run.mcap"))
        if not logs:
            raise RuntimeError(f"benchrig run left no log (exit {code}): {lines[-5:]}")
        log = open_log(logs[0])
        plan = json.loads(log.attachments["plan.json"].data)
        tx = log.table("/can/tx")["log_time_ns"]
        first_frame_s = (int(tx.min()) - started_ns) / 1e9
        last_frame_s = (int(tx.max()) - started_ns) / 1e9
        span_s, kinds = _steps(log, plan)
    plan_cold_s, plan_warm_s = _first(dry, "plan:"), _first(lines, "plan:")
    plan_one_core_s = _first(serial, "plan:")
    cold_extra_s = (plan_cold_s or 0.0) - (plan_warm_s or 0.0)
    summary = _after(lines, "log:")  # the summary's first line follows the run's log line
    files = _first(lines, "report:")
    estimate = float(plan.get("estimated_duration_s", plan.get("duration_s", 0.0)))
    return {
        "protocol": protocol.name,
        "exit_code": code,
        "plan_printed_s": plan_warm_s,
        "plan_printed_cold_s": plan_cold_s,
        "plan_printed_cold_one_core_s": plan_one_core_s,
        "load_before": round(load_before, 2),
        "recording_s": _first(lines, "recording to"),
        "first_frame_s": round(first_frame_s, 3),
        "first_frame_cold_s": round(first_frame_s + cold_extra_s, 3),
        "plan_estimate_s": round(estimate, 2),
        "run_span_s": round(span_s, 2),
        "estimate_error_ratio": round(estimate / span_s - 1.0, 4),
        "last_frame_s": round(last_frame_s, 2),
        "summary_after_last_frame_s": None if summary is None else round(summary - last_frame_s, 3),
        "report_line_after_last_frame_s": None if files is None else round(files - last_frame_s, 3),
        "exit_after_summary_s": None if summary is None else round(wall_s - summary, 3),
        "wall_s": round(wall_s, 2),
        "wall_vs_estimate_ratio": round(wall_s / estimate, 3),
        "steps": kinds,
    }


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key}: {value}")

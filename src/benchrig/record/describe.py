"""The story of a run, from its log alone: what ran, on what, how it ended, what went wrong.

``describe(log)`` is what ``benchrig replay`` prints: the run (protocol, rig, simulated,
outcome and reason from ``/run/lifecycle``), channels with counts and rates, duration, steps
with timings (``/protocol/step`` start and end paired), and the problems found: truncation,
messages dropped or missing, gaps in high-rate channels, a run that never ended, received CAN
frames that were ignored (by reason, from the ``benchrig.can`` metadata) and a safe state that
could not be verified (``benchrig.safe_state``), and every ``/run/event`` warning or error (a
missed reply, an absorbed failure). Repeats count from 1, as in ``benchrig validate`` and the
report (the log's ``repeat`` field is the 0-based index).
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np
import pandas as pd

from benchrig.record import schemas
from benchrig.record.reader import BenchLog

DESCRIBE_SCHEMA_VERSION = 2  # 2: repeats count from 1; warning events are problems
HIGH_RATE_HZ = 50.0  # channels at least this fast are checked for gaps
GAP_FACTOR = 10.0  # a gap is this many median intervals ...
GAP_MIN_S = 0.25  # ... and at least this long
MAX_GAPS_LISTED = 10


def _iso(ns: int | None) -> str | None:
    return None if ns is None else str(pd.Timestamp(ns, unit="ns", tz="UTC").isoformat())


def _plain(value: Any) -> Any:
    """A cell of a DataFrame as a JSON value (NaN and NA become None)."""
    if value is None or value is pd.NA:
        return None
    if isinstance(value, float) and np.isnan(value):
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value


def _rows(log: BenchLog, topic: str) -> list[dict[str, Any]]:
    if topic not in log.channels:
        return []
    frame = log.table(topic)
    columns = list(frame.columns)
    return [
        {name: _plain(value) for name, value in zip(columns, row, strict=True)}
        for row in frame.itertuples(index=False, name=None)
    ]


def _run(log: BenchLog) -> dict[str, Any]:
    """What the run was, from ``/run/lifecycle`` and the ``benchrig`` metadata."""
    info = log.metadata.get("benchrig", {})
    lifecycle = _rows(log, schemas.RUN_LIFECYCLE)
    started = next((row for row in lifecycle if row.get("event") == "started"), None)
    ended = next((row for row in reversed(lifecycle) if row.get("event") == "ended"), None)
    first = started or ended or {}
    simulated = first.get("simulated")
    if simulated is None and "simulated" in info:
        simulated = info["simulated"] == "true"
    return {
        "protocol": first.get("protocol") or info.get("protocol_path") or None,
        "rig": first.get("rig") or info.get("rig_name") or None,
        "simulated": simulated,
        "outcome": None if ended is None else ended.get("outcome"),
        "reason": None if ended is None else ended.get("reason"),
        "exit_code": None if ended is None else ended.get("exit_code"),
        "traceback": None if ended is None else ended.get("traceback"),
        "ended": ended is not None,
        "started_at": _iso(started["log_time_ns"]) if started else None,
        "ended_at": _iso(ended["log_time_ns"]) if ended else None,
        "benchrig_version": info.get("version"),
        "git_describe": info.get("git_describe"),
        "host": info.get("host"),
        "operator": info.get("operator"),
        "protocol_sha256": info.get("protocol_sha256"),
        "rig_sha256": info.get("rig_sha256"),
    }


def _steps(
    log: BenchLog, origin_ns: int
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[tuple[int, int]]]:
    """Steps with timings (a start paired with the next end of the same index), the problems
    found on the way, and each step's time interval in ns (open steps run to the log's end)."""
    steps: list[dict[str, Any]] = []
    problems: list[dict[str, Any]] = []
    open_steps: dict[Any, dict[str, Any]] = {}
    for row in _rows(log, schemas.PROTOCOL_STEP):
        key = row.get("index")
        stamp = row["log_time_ns"]
        if row.get("event") == "start":
            if key in open_steps:
                problems.append(
                    _problem("step_not_ended", f"step {key} started again before it ended")
                )
            step = {
                "index": key,
                "kind": row.get("kind"),
                "label": row.get("label"),
                "configuration": row.get("configuration"),
                "repeat": None if row.get("repeat") is None else int(row["repeat"]) + 1,
                "start_s": (stamp - origin_ns) / 1e9,
                "end_s": None,
                "duration_s": None,
                "ok": None,
                "detail": None,
                "_start_ns": stamp,
            }
            open_steps[key] = step
            steps.append(step)
        elif row.get("event") == "end":
            ended: dict[str, Any] | None = open_steps.pop(key, None)
            if ended is None:
                problems.append(_problem("step_unpaired", f"step {key} ended but never started"))
                continue
            ended["end_s"] = (stamp - origin_ns) / 1e9
            ended["duration_s"] = (stamp - ended["_start_ns"]) / 1e9
            ended["ok"] = row.get("ok")
            ended["detail"] = row.get("detail")
            if row.get("ok") is False:
                problems.append(
                    _problem(
                        "step_failed", f"step {key} ({ended['label']}) failed: {row.get('detail')}"
                    )
                )
    for key, unfinished in open_steps.items():
        problems.append(
            _problem("step_not_ended", f"step {key} ({unfinished['label']}) never ended")
        )
    last = log.end_ns or 0
    intervals = [
        (
            s["_start_ns"],
            last if s["duration_s"] is None else s["_start_ns"] + int(s["duration_s"] * 1e9),
        )
        for s in steps
    ]
    for step in steps:
        del step["_start_ns"]
    return steps, problems, intervals


def _problem(kind: str, message: str, **extra: Any) -> dict[str, Any]:
    return {"kind": kind, "message": message, **extra}


def _gaps(log: BenchLog, intervals: list[tuple[int, int]], origin_ns: int) -> list[dict[str, Any]]:
    """Silences in high-rate channels (within steps, when the log has steps)."""
    found: list[dict[str, Any]] = []
    for topic, info in log.channels.items():
        if info.rate_hz is None or info.rate_hz < HIGH_RATE_HZ or info.message_count < 20:
            continue
        times = log.log_times_ns(topic)
        deltas = np.diff(times)
        median = float(np.median(deltas))
        threshold = max(GAP_FACTOR * median, GAP_MIN_S * 1e9)
        where = np.flatnonzero(deltas > threshold)
        for i in where.tolist():
            start, end = int(times[i]), int(times[i + 1])
            if intervals and not any(a < end and start < b for a, b in intervals):
                continue
            found.append(
                _problem(
                    "gap",
                    f"{topic}: no message for {(end - start) / 1e9:.3f} s at "
                    f"t = {(start - origin_ns) / 1e9:.3f} s (median interval "
                    f"{median / 1e6:.3f} ms)",
                    topic=topic,
                    at_s=(start - origin_ns) / 1e9,
                    gap_s=(end - start) / 1e9,
                )
            )
    found.sort(key=lambda p: -p["gap_s"])
    if len(found) > MAX_GAPS_LISTED:
        more = len(found) - MAX_GAPS_LISTED
        found = [*found[:MAX_GAPS_LISTED], _problem("gap", f"... and {more} shorter gaps")]
    return found


#: Counters of ``benchrig.can`` besides the ignored frames that name absorbed failures.
_BUS_FAILURE_COUNTERS = ("listener_errors", "tx_listener_errors", "receive_errors")


def _bus_problems(metadata: dict[str, dict[str, str]]) -> list[dict[str, Any]]:
    """Ignored frames by reason and absorbed failures per bus, and an unverified safe state."""
    problems: list[dict[str, Any]] = []
    for bus, text in sorted(metadata.get("benchrig.can", {}).items()):
        try:
            counters = json.loads(text)
            ignored = {str(k): int(v) for k, v in (counters.get("ignored") or {}).items()}
        except (ValueError, TypeError, AttributeError):
            problems.append(_problem("damaged", f"benchrig.can metadata of bus {bus} unreadable"))
            continue
        if sum(ignored.values()):
            counts = ", ".join(f"{reason} {n}" for reason, n in sorted(ignored.items()) if n)
            problems.append(
                _problem(
                    "ignored_frames",
                    f"CAN bus {bus}: {sum(ignored.values())} received frames ignored ({counts}):"
                    " classified and counted, never decoded",
                    bus=bus,
                    counts=ignored,
                )
            )
        failures = {k: counters.get(k) for k in _BUS_FAILURE_COUNTERS if counters.get(k)}
        if failures:
            listed = ", ".join(f"{k} {v}" for k, v in failures.items())
            last = counters.get("last_receive_error")
            problems.append(
                _problem(
                    "bus_failures",
                    f"CAN bus {bus}: failures absorbed ({listed})"
                    + (f"; last: {last}" if last else ""),
                    bus=bus,
                )
            )
    safe = metadata.get("benchrig.safe_state", {})
    if safe.get("verified") == "false":
        details = "; ".join(v for k, v in sorted(safe.items()) if k != "verified")
        problems.append(_problem("safe_state", f"SAFE STATE NOT VERIFIED: {details}"))
    return problems


def describe(log: BenchLog) -> dict[str, Any]:
    """The run story as one JSON-ready dict (``schema_version`` 2)."""
    origin = log.start_ns or 0
    run = _run(log)
    steps, step_problems, intervals = _steps(log, origin)
    integrity = log.integrity
    problems: list[dict[str, Any]] = []
    if integrity.truncated:
        problems.append(_problem("truncated", integrity.describe()[0]))
    if integrity.dropped_by_recorder:
        problems.append(
            _problem(
                "dropped",
                f"the recorder dropped {integrity.dropped_by_recorder} messages (queue full)",
                count=integrity.dropped_by_recorder,
            )
        )
    for topic, count in sorted(integrity.missing_messages.items()):
        problems.append(
            _problem(
                "missing",
                f"{count} messages missing on {topic} (sequence gaps)",
                topic=topic,
                count=count,
            )
        )
    if integrity.damaged_chunks:
        problems.append(_problem("damaged", f"{integrity.damaged_chunks} damaged chunks skipped"))
    for text in integrity.problems:
        problems.append(_problem("damaged", text))
    if not run["ended"]:
        problems.append(_problem("not_ended", "the log has no /run/lifecycle 'ended' message"))
    elif run["outcome"] not in (None, "completed"):
        problems.append(_problem("outcome", f"the run {run['outcome']}: {run['reason']}"))
    problems.extend(_bus_problems(log.metadata))
    problems.extend(step_problems)
    problems.extend(_gaps(log, intervals, origin))
    for event in _rows(log, schemas.RUN_EVENT):
        if event.get("level") in ("warning", "error"):
            problems.append(
                _problem(
                    "event",
                    f"{event.get('level')} from {event.get('source')}: {event.get('message')}",
                    level=event.get("level"),
                    at_s=(event["log_time_ns"] - origin) / 1e9,
                )
            )
    channels = [
        {
            "topic": info.topic,
            "schema": info.schema_name,
            "messages": info.message_count,
            "rate_hz": None if info.rate_hz is None else round(info.rate_hz, 3),
            "first_s": None if info.first_ns is None else (info.first_ns - origin) / 1e9,
            "last_s": None if info.last_ns is None else (info.last_ns - origin) / 1e9,
        }
        for info in log.channels.values()
    ]
    return {
        "schema_version": DESCRIBE_SCHEMA_VERSION,
        "log": str(log.path),
        "run": run,
        "start_time": _iso(log.start_ns),
        "end_time": _iso(log.end_ns),
        "duration_s": log.duration_s,
        "messages": log.message_count,
        "channels": channels,
        "steps": steps,
        "problems": problems,
        "integrity": integrity.to_dict(),
        "attachments": [
            {
                "name": a.name,
                "media_type": a.media_type,
                "bytes": len(a.data),
                "sha256": hashlib.sha256(a.data).hexdigest(),
            }
            for a in log.attachments.values()
        ],
        "metadata": log.metadata,
    }

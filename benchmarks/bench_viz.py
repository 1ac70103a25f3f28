"""Benchmark of benchrig.viz: rebuilding a long run's Rerun views from its MCAP log.

A synthetic log of a 60 s run (``--quick``: 10 s) is written with ``benchrig.record.Recorder``
in the real topic shapes: two motors at 1 kHz (state, command, and a CAN frame each way per
motor and cycle), the scale and the model's prediction at 10 Hz, a step, a prompt and a stage
update every second, one geometry. Figures (``python benchmarks/run.py --only viz``):

- ``rebuild_s``: ``rebuild_from_log(log, save=...)`` end to end (open the log, build the
  tables, translate, send, finish the .rrd); target under 3 s for the 60 s run.
- ``rebuild_every_pose_s``: the same with the leg drawn at every motor reply (no 100 Hz cap).
- ``per_row_log_rows_per_s``: the baseline, the same scalar rows sent with one ``set_time`` +
  ``log`` call each (measured on a slice), ``per_row_projected_s`` for every row rebuilt, and
  ``columns_vs_per_row_speedup`` = projected / ``rebuild_s``.
- ``live_write_us_per_msg``: what ``RerunSink.write`` costs the control loop per message, and
  ``live_translate_us_per_msg`` what its thread then spends per message (motor states).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import can
import numpy as np
import rerun as rr

from benchrig.model import Calibration, LinkLengths, inverse_kinematics, preset
from benchrig.plan import Plan, PlannedConfiguration, PlannedPose, PlanStep, PoseParams, PoseStep
from benchrig.record import Recorder, open_log, schemas
from benchrig.viz import RerunSink, ViewerTarget, ViewOptions, rebuild_from_log
from benchrig.viz.paths import TIMELINE

TARGET_S = 3.0
OFFSET_RAD = -math.pi / 2
CALIBRATION = {"A": (OFFSET_RAD, 1.0), "D": (OFFSET_RAD, -1.0)}


def _plan(lengths: LinkLengths) -> bytes:
    """plan.json of the synthetic run: one configuration, a pose step at every fourth index."""
    calibration = {m: Calibration(o, 1 if d > 0 else -1) for m, (o, d) in CALIBRATION.items()}
    ik = inverse_kinematics(lengths, 0.01, -0.15)
    q = {k: float(getattr(ik, f"q_{k.lower()}")) for k in "ABCD"}
    pose = PlannedPose(
        foot_m=(0.01, -0.15),
        mode="-+",
        q_rad=q,
        motor_position_rad={m: calibration[m].motor_position(q[m]) for m in ("A", "D")},
        condition_number=5.0,
        max_fx_per_nm=20.0,
        fx_torque_signs=(1, -1),
        source="foot",
    )
    steps: list[PlanStep] = [
        PoseStep(
            index=i,
            label=f"step {i}",
            configuration="baseline",
            repeat=None,
            position="synthetic:1:1",
            duration_s=1.0,
            params=PoseParams(pose=pose, speed_m_s=0.1),
        )
        for i in range(0, 1000, 4)
    ]
    config = PlannedConfiguration(
        name="baseline",
        preset="baseline",
        lengths=lengths,
        axis_moves_mm={},
        prompt_changes={},
        setup_text=None,
        tolerance_abs_n=2.0,
        tolerance_rel=0.1,
    )
    plan = Plan(
        protocol="synthetic",
        rig="synthetic",
        simulated=True,
        configurations=[config],
        steps=steps,
        marginal_band=0.2,
        control_rate_hz=1000.0,
        scale_sign=-1,
        torque_constant_nm_per_a={"A": 0.78, "D": 0.78},
        calibration=calibration,
    )
    return plan.to_json()


def write_synthetic_log(path: Path, duration_s: float, rate_hz: float = 1000.0) -> int:
    """A run-shaped log of ``duration_s`` with two motors at ``rate_hz``; returns messages."""
    lengths = preset("baseline")
    cycles = round(duration_s * rate_hz)
    recorder = Recorder(path, queue_size=12 * cycles + 10_000, overwrite=True)
    recorder.start(
        {"benchrig": {"rig_name": "synthetic", "simulated": "true"}},
        [("plan.json", "application/json", _plan(lengths))],
    )
    t0 = time.time_ns()
    dt = round(1e9 / rate_hz)
    recorder.write(
        schemas.PROTOCOL_GEOMETRY, {"configuration": "baseline", "lengths_m": lengths.as_dict()}, t0
    )
    t = np.arange(cycles) / rate_hz
    foot = inverse_kinematics(
        lengths, 0.01 + 0.04 * np.sin(np.pi * t), -0.15 + 0.02 * np.cos(np.pi * t)
    )
    q = {"A": foot.q_a, "D": foot.q_d}
    frames = {
        name: can.Message(arbitration_id=cid, is_extended_id=False, data=bytes(8), timestamp=0.0)
        for name, cid in (("A", 0x68), ("D", 0x69))
    }
    every = max(1, round(rate_hz / 10))
    per_second = max(1, round(rate_hz))
    for i in range(cycles):
        stamp = t0 + (i + 1) * dt
        for motor in ("A", "D"):
            offset, direction = CALIBRATION[motor]
            link = float(q[motor][i])
            position = (link - offset) / direction
            current = 0.8 * math.sin(0.5 * i / rate_hz)
            recorder.write(
                schemas.motor_command_topic(motor),
                {
                    "motor_id": frames[motor].arbitration_id,
                    "kind": "track",
                    "position_rad": position,
                    "velocity_rad_s": 0.0,
                    "kp": 20.0,
                    "kd": 0.5,
                    "torque_nm": 0.78 * current,
                    "current_a": current,
                },
                stamp,
            )
            recorder.write_can(frames[motor], "tx", "can0", stamp)
            recorder.write(
                schemas.motor_state_topic(motor),
                {
                    "motor_id": frames[motor].arbitration_id,
                    "position_rad": position,
                    "velocity_rad_s": 0.0,
                    "current_a": current,
                    "torque_nm": 0.78 * current,
                    "temperature_c": 30.0 + i / cycles,
                    "error": 0,
                    "error_name": "none",
                    "joint_angle_rad": link,
                },
                stamp + 200_000,
            )
            recorder.write_can(frames[motor], "rx", "can0", stamp + 200_000)
        if i % every == 0:
            recorder.write(
                schemas.SCALE_SAMPLE,
                {
                    "raw": "US,GS,+0002.1kg",
                    "value": 2.1,
                    "unit": "kg",
                    "force_n": 20.6,
                    "stable": True,
                    "overload": False,
                    "mode": "gross",
                    "source": "serial",
                },
                stamp + 300_000,
            )
            recorder.write(
                schemas.MODEL_PREDICTION,
                {
                    "configuration": "baseline",
                    "repeat": 0,
                    "sample_index": i // every,
                    "fx_n": -20.0,
                    "fy_n": -80.0,
                    "scale_force_n": 20.0,
                    "q_a_rad": float(q["A"][i]),
                    "q_d_rad": float(q["D"][i]),
                    "tau_a_nm": 0.39,
                    "tau_d_nm": -0.39,
                    "condition_number": 5.0,
                },
                stamp + 400_000,
            )
        if i % per_second == 0:
            index = i // per_second
            for event, offset_ns in (("start", 500_000), ("end", 900_000)):
                recorder.write(
                    schemas.PROTOCOL_STEP,
                    {
                        "event": event,
                        "index": index,
                        "kind": "pose",
                        "label": f"step {index}",
                        "configuration": "baseline",
                        "repeat": index % 3,
                        "ok": True if event == "end" else None,
                        "detail": "",
                    },
                    stamp + offset_ns,
                )
            recorder.write(
                schemas.PROTOCOL_PROMPT,
                {"text": "Clamp", "answer": "yes", "answered_by": "bench", "action": "clamp"},
                stamp + 700_000,
            )
            recorder.write(
                schemas.stage_position_topic("N"),
                {"axis": "N", "position_mm": 100.0, "target_mm": 100.0, "moving": False},
                stamp + 800_000,
            )
    recorder.close("completed", "synthetic benchmark log")
    return recorder.stats.messages_written + 2


def _rebuild(log_path: Path, out: Path, options: ViewOptions | None) -> tuple[float, int]:
    started = time.perf_counter()
    result = rebuild_from_log(log_path, save=out, options=options)
    return time.perf_counter() - started, result.rows_sent


def _per_row_rate(log_path: Path, out: Path, rows: int) -> float:
    """The baseline: one ``set_time`` + ``log`` per scalar row, on a slice of the same data."""
    bench_log = open_log(log_path)
    frame = bench_log.table(schemas.motor_state_topic("A")).iloc[:rows]
    times = frame["log_time_ns"].to_numpy(dtype=np.int64).tolist()
    values = frame["current_a"].to_numpy(dtype=np.float64).tolist()
    rec = rr.RecordingStream("benchrig_bench_per_row", make_default=False)
    rec.save(out)
    started = time.perf_counter()
    for stamp, value in zip(times, values, strict=True):
        rec.set_time(TIMELINE, timestamp=np.datetime64(stamp, "ns"))
        rec.log("/motor/A/current/reported", rr.Scalars(value))
    rec.flush()
    seconds = time.perf_counter() - started
    rec.disconnect()
    return len(times) / seconds


def _live_costs(folder: Path, count: int) -> tuple[float, float]:
    """Microseconds per message of ``RerunSink.write`` (the control loop's side) and of the
    sink thread's translation (the stamps lie ahead, so all of it happens in ``close()``)."""
    sink = RerunSink(ViewerTarget(save=folder / "live.rrd"))
    message = {
        "motor_id": 104,
        "position_rad": 0.1,
        "velocity_rad_s": 0.0,
        "current_a": 0.5,
        "torque_nm": 0.39,
        "temperature_c": 30.0,
        "error": 0,
        "error_name": "none",
        "joint_angle_rad": -1.4,
    }
    base = time.time_ns()
    write = sink.write
    try:
        started = time.perf_counter()
        for i in range(count):
            write("/motor/A/state", message, base + i * 1_000_000)
        seconds = time.perf_counter() - started
    finally:
        closing = time.perf_counter()
        sink.close()
        translating = time.perf_counter() - closing
    return seconds / count * 1e6, translating / count * 1e6


def run(quick: bool = False) -> dict[str, Any]:
    """Measure and return the figures (see the module docstring)."""
    duration_s = 10.0 if quick else 60.0
    repeats = 1 if quick else 3
    figures: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        log_path = root / "synthetic.mcap"
        started = time.perf_counter()
        messages = write_synthetic_log(log_path, duration_s)
        figures["log_duration_s"] = duration_s
        figures["log_motors"] = 2
        figures["log_rate_hz"] = 1000.0
        figures["log_messages"] = messages
        figures["log_mb"] = round(log_path.stat().st_size / 1e6, 2)
        figures["log_write_s"] = round(time.perf_counter() - started, 2)
        best, rows = min(_rebuild(log_path, root / "views.rrd", None) for _ in range(repeats))
        figures["rebuild_s"] = round(best, 3)
        figures["rebuild_rows"] = rows
        figures["rebuild_rows_per_s"] = round(rows / best)
        figures["rrd_mb"] = round((root / "views.rrd").stat().st_size / 1e6, 2)
        figures["rebuild_target_s"] = TARGET_S if not quick else TARGET_S * duration_s / 60.0
        figures["rebuild_under_target"] = best < figures["rebuild_target_s"]
        every, every_rows = _rebuild(log_path, root / "every.rrd", ViewOptions(leg_rate_hz=None))
        figures["rebuild_every_pose_s"] = round(every, 3)
        figures["rebuild_every_pose_rows"] = every_rows
        per_row = _per_row_rate(log_path, root / "per_row.rrd", 5_000 if quick else 20_000)
        figures["per_row_log_rows_per_s"] = round(per_row)
        figures["per_row_projected_s"] = round(rows / per_row, 2)
        figures["columns_vs_per_row_speedup"] = round(rows / per_row / best, 1)
        write_us, translate_us = _live_costs(root, 50_000 if quick else 200_000)
        figures["live_write_us_per_msg"] = round(write_us, 3)
        figures["live_translate_us_per_msg"] = round(translate_us, 3)
    return figures


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key}: {value}")

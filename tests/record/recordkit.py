"""Helpers of the record tests: a synthetic run written the way the runner writes one."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from benchrig.record import Recorder

BASE_NS = 1_700_000_000_000_000_000
PROTOCOL_YAML = b"name: pull_force\nsteps:\n  - ramp: {current: 2 A}\n"
RIG_YAML = b"rig: simulated-bench\nmotors:\n  A: {id: 104, protocol: mit-v3}\n  D: {id: 105, protocol: mit-v3}\n"
PLAN_JSON = bytes(range(256)) * 40  # binary on purpose: attachments are bytes, not text

METADATA = {
    "benchrig": {
        "version": "0.1.0",
        "git_describe": "v0.1-3-gabc",
        "host": "bench-pc",
        "operator": "ada",
        "rig_name": "simulated-bench",
        "simulated": "true",
        "start_time": "2023-11-14T22:13:20+00:00",
        "protocol_name": "pull_force",
        "protocol_path": "protocols/pull_force.yaml",
        "protocol_sha256": "0" * 64,
        "rig_path": "(built in)",
        "rig_sha256": "1" * 64,
    },
    "model": {"scale_sign": "-1", "control_rate_hz": "500.0"},
}
ATTACHMENTS = [
    ("protocol.yaml", "application/yaml", PROTOCOL_YAML),
    ("rig.yaml", "application/yaml", RIG_YAML),
    ("plan.json", "application/json", PLAN_JSON),
]


def frame(i: int, *, extended: bool = True) -> can.Message:
    """A frame whose content encodes ``i`` (so order and loss are visible)."""
    return can.Message(
        arbitration_id=(0x2968 if extended else 0x68) + (i % 2),
        is_extended_id=extended,
        data=i.to_bytes(8, "little"),
        timestamp=1_700_000_000.0 + i * 1e-4,
    )


def state(i: int, motor_id: int) -> dict[str, Any]:
    """A motor state whose values encode ``i``."""
    return {
        "motor_id": motor_id,
        "position_rad": i * 0.001,
        "velocity_rad_s": -i * 0.01,
        "current_a": 1.5,
        "torque_nm": i * 0.5,  # integer-valued floats must still read back as floats
        "temperature_c": 30 + i % 7,
        "error": i % 3,
        "error_name": ["none", "over-temperature", "over-current"][i % 3],
        "joint_angle_rad": None if i % 10 == 0 else i * 0.002,
    }


@dataclass
class Truth:
    """What a synthetic run wrote, per topic, in order."""

    path: Path
    can: dict[str, list[can.Message]] = field(default_factory=dict)
    messages: dict[str, list[dict[str, Any]]] = field(default_factory=dict)


def write_run(path: Path, *, frames: int = 4000, states: int = 400, **recorder: Any) -> Truth:
    """A run like the runner's: a CAN thread, a state thread, the main thread's events."""
    truth = Truth(path)
    tx = [frame(i) for i in range(0, frames, 2)]
    rx = [frame(i) for i in range(1, frames, 2)]
    truth.can = {"/can/tx": tx, "/can/rx": rx}
    state_a = [state(i, 104) for i in range(states)]
    state_d = [state(i + 1, 105) for i in range(states)]
    truth.messages["/motor/A/state"] = state_a
    truth.messages["/motor/D/state"] = state_d
    rec = Recorder(path, **recorder)
    rec.start(METADATA, ATTACHMENTS)

    def can_loop() -> None:
        for a, b in zip(tx, rx, strict=True):
            rec.write_can(a, "tx", "can0")
            rec.write_can(b, "rx", "can0")

    def state_loop() -> None:
        for a, d in zip(state_a, state_d, strict=True):
            rec.write("/motor/A/state", a)
            rec.write("/motor/D/state", d)

    threads = [threading.Thread(target=can_loop), threading.Thread(target=state_loop)]
    for thread in threads:
        thread.start()
    geometry = {
        "configuration": "baseline",
        "lengths_m": {"A": 0.1, "B": 0.2, "C": 0.2, "D": 0.1, "E": 0.05, "N": 0.1},
    }
    steps = [
        {
            "event": "start",
            "index": 0,
            "kind": "ramp",
            "label": "ramp A",
            "configuration": "baseline",
            "repeat": 1,
        },
        {
            "event": "end",
            "index": 0,
            "kind": "ramp",
            "label": "ramp A",
            "configuration": "baseline",
            "repeat": 1,
            "ok": True,
            "detail": "12 samples",
        },
    ]
    scale = [
        {
            "raw": "ST,GS,+  12.35kg",
            "value": 12.35,
            "unit": "kg",
            "force_n": 121.11,
            "stable": True,
            "overload": False,
            "mode": "gross",
            "source": "serial",
        },
        {
            "raw": "US,GS,+  12.40kg",
            "value": 12.4,
            "unit": "kg",
            "force_n": 121.6,
            "stable": False,
            "overload": False,
            "mode": "gross",
            "source": "serial",
        },
    ]
    for topic, items in (
        ("/protocol/geometry", [geometry]),
        ("/protocol/step", steps),
        ("/scale/sample", scale),
    ):
        truth.messages[topic] = items
        for item in items:
            rec.write(topic, item)
            time.sleep(0.001)
    for thread in threads:
        thread.join()
    rec.close("completed", "all steps done", None, 0)
    return truth

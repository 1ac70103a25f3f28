"""Soak: back-to-back pull_force runs on the twin with random faults injected.

Counts runs that leave a motor energised (the last frame a motor twin received is not the
zero-torque frame, or the twin still applies torque) and runs whose log does not open. Both
must be zero. The baseline figure is the fault-free run's duration, measured in the same soak.
Full: 50 runs of ``protocols/pull_force.yaml`` (about 40 min); ``--quick``: 6 runs of
``fixtures/protocols/quick_pull.yaml``.
"""

from __future__ import annotations

import collections
import random
import shutil
import tempfile
import time
from pathlib import Path

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import open_log
from benchrig.runner import RunOptions, run_plan

ROOT = Path(__file__).resolve().parents[1]
QUANTUM_NM = 24.0 / 4095


def _random_fault(rng: random.Random, horizon_s: float) -> list[str]:
    at = round(rng.uniform(1.0, horizon_s), 2)
    motor = rng.choice("AD")
    return rng.choice(
        [
            [],
            ["weak_motor=0.7"],
            [f"motor_silent={motor}@{at}"],
            [f"scale_disconnect={at}"],
            [f"over_temperature={motor}@{at}"],
            [f"bus_errors=40@{at}"],
            ["torque_constant_error=0.9"],
            ["friction=0.05"],
        ]
    )


def _energised(sim) -> list[str]:
    left = []
    for joint, twin in sim.twins.items():
        last = twin.last_frame()
        fields = last.fields if last is not None else {}
        off = (
            last is not None
            and fields.get("kp", 1) == 0
            and fields.get("kd", 1) == 0
            and abs(fields.get("torque_nm", 1.0)) <= QUANTUM_NM
        )
        applied = abs(sim.world.joints[joint].firmware_torque_nm)
        if not off or applied > QUANTUM_NM:
            left.append(joint)
    return left


def run(quick: bool = False) -> dict[str, object]:
    runs = 6 if quick else 50
    protocol_path = ROOT / (
        "fixtures/protocols/quick_pull.yaml" if quick else "protocols/pull_force.yaml"
    )
    protocol, rig = load_protocol(protocol_path), load_rig(None)
    plan = make_plan(protocol, rig)
    rng = random.Random(20261212)
    outcomes: collections.Counter[str] = collections.Counter()
    energised = unreadable = 0
    durations: dict[str, list[float]] = collections.defaultdict(list)
    problems: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs):
            faults = [] if i == 0 else _random_fault(rng, 0.9 * plan.duration_s)
            seen = {}
            started = time.perf_counter()
            result = run_plan(
                plan,
                protocol,
                rig,
                lambda text, action: "yes",
                RunOptions(
                    out_dir=Path(tmp),
                    sim_faults=faults,
                    on_session=lambda s, seen=seen: seen.setdefault("sim", s.sim),
                ),
            )
            durations["faulty" if faults else "clean"].append(time.perf_counter() - started)
            outcomes[result.outcome] += 1
            left = _energised(seen["sim"])
            if left:
                energised += 1
                problems.append(f"run {i} {faults}: motors {left} left energised")
            try:
                log = open_log(result.log_path)
                log.table("/can/tx")
            except Exception as err:
                unreadable += 1
                problems.append(f"run {i} {faults}: log unreadable: {err}")
            shutil.rmtree(result.run_dir, ignore_errors=True)
    clean = sum(durations["clean"]) / max(1, len(durations["clean"]))
    faulty = durations["faulty"]
    return {
        "protocol": protocol_path.name,
        "runs": runs,
        "outcomes": dict(outcomes),
        "runs_leaving_a_motor_energised": energised,
        "runs_with_unreadable_log": unreadable,
        "clean_run_s": round(clean, 2),
        "faulty_run_mean_s": round(sum(faulty) / max(1, len(faulty)), 2),
        "faulty_over_clean_duration": round(sum(faulty) / max(1, len(faulty)) / clean, 3),
        "problems": problems,
    }

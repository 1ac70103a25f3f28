"""Frames injected on the simulated rig's CAN channel during a run, and what came of them.

A second python-can ``virtual`` bus on the rig's channel is one more node on the bus: during
the first ``hold`` step (both motors at 1 A) it sends the frames of a case, or the case does
something physical (a motor re-zeroes without a frame, the adapter is unplugged). The run's
result, its log and the frames each twin received last tell what happened.

``python tests/faults/bus_injection.py [PROTOCOL]`` runs every case on
``fixtures/protocols/quick_pull.yaml`` (or PROTOCOL) and prints the table of the README's
Safety section; the tests run them on the shorter ``tests/faults/hold_pull.yaml``.
"""

from __future__ import annotations

import random
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import can

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import BenchLog, open_log
from benchrig.runner import RunOptions, RunResult, run_plan

HERE = Path(__file__).resolve().parent
HOLD_PULL = HERE / "hold_pull.yaml"
QUICK_PULL = HERE.parents[1] / "fixtures" / "protocols" / "quick_pull.yaml"
MOTOR_IDS = {"A": 104, "D": 105}  # the built-in simulated rig's
#: Frames go out this long after the hold starts (the ramp to 1 A is over by then).
INJECT_AFTER_S = 0.03


def v3(mode: int, motor_id: int, data: bytes = b"", **kw: Any) -> can.Message:
    """A V3 frame ``(mode << 8) | id`` (extended id)."""
    return can.Message(arbitration_id=(mode << 8) | motor_id, is_extended_id=True, data=data, **kw)


def legacy(arbitration_id: int, data: bytes = b"", **kw: Any) -> can.Message:
    """A legacy frame (standard id)."""
    return can.Message(arbitration_id=arbitration_id, is_extended_id=False, data=data, **kw)


def _ours(msg: can.Message) -> bool:
    """A well-formed frame to or from one of our motors, under either variant."""
    from benchrig.devices import classify_legacy, classify_v3

    return any(
        c.well_formed and c.motor_id in MOTOR_IDS.values()
        for c in (classify_v3(msg), classify_legacy(msg))
    )


def _garbage(session: Any, seed: int = 11, count: int = 400) -> list[can.Message]:
    """Random frames: random ids (biased to the motors' ids), flags, DLC 0-8 with a payload
    of any length; a well-formed frame to or from our motors is left out (a command from
    another node or a forged reply are cases of their own)."""
    rng = random.Random(seed)
    frames: list[can.Message] = []
    while len(frames) < count:
        extended = rng.random() < 0.7
        if extended:
            mode = rng.choice([0, 1, 3, 5, 6, 7, 8, 9, 0x29, 0x2A, rng.randrange(0x1FFFFF)])
            ident = (mode << 8) | rng.choice([104, 105, 1, 0, rng.randrange(256)])
        else:
            ident = rng.choice([0, 104, 105, rng.randrange(0x800)])
        remote = rng.random() < 0.2
        msg = can.Message(
            arbitration_id=ident,
            is_extended_id=extended,
            is_remote_frame=remote,
            dlc=rng.randrange(9),
            data=b"" if remote else bytes(rng.randrange(256) for _ in range(rng.randrange(9))),
            check=False,
        )
        if not _ours(msg):
            frames.append(msg)
    return frames


def _flood(session: Any, count: int = 5000) -> list[can.Message]:
    """Well-formed traffic of other nodes: MIT commands and replies of motors 1..99."""
    zero = bytes.fromhex("0000007fff7ff7ff")
    return [v3(0x29 if i % 2 else 8, 1 + i % 99, bytes(8) if i % 2 else zero) for i in range(count)]


def _reply_of(session: Any, motor: str, position_rad: float | None = None) -> can.Message:
    """A well-formed reply of ``motor`` at its present state (or at ``position_rad``)."""
    from benchrig.devices import MotorReply

    driver = session.bench.motors[motor]
    state = driver.state
    return driver.codec.encode_reply(
        MotorReply(
            motor_id=driver.motor_id,
            position_rad=state.position_rad if position_rad is None else position_rad,
            velocity_rad_s=state.velocity_rad_s,
            current_a=state.current_a,
            torque_nm=state.torque_nm,
            temperature_c=state.temperature_c,
            error=0,
        )
    )


def _duplicates(session: Any) -> list[can.Message]:
    """573 copies of motor A's reply at its present state (a node replaying the bus)."""
    return [_reply_of(session, "A") for _ in range(573)]


def _forged(session: Any) -> list[can.Message]:
    """One well-formed reply of motor A reporting a position 1.5 rad from where it is."""
    return [_reply_of(session, "A", session.bench.motors["A"].state.position_rad + 1.5)]


def _rezero(session: Any) -> None:
    session.sim.world.set_zero("A")  # the encoder's zero moves, no frame on the bus


def _unplug(session: Any) -> None:
    session.bench.bus.inner.shutdown()  # the adapter vanishes: nothing can be sent


def _frames(*frames: can.Message) -> Callable[[Any], list[can.Message]]:
    return lambda session: list(frames)


@dataclass(frozen=True)
class Case:
    """One injection: the frames (or a physical action), the firmware, the expected exit."""

    name: str
    what: str
    frames: Callable[[Any], list[can.Message]] = lambda session: []
    action: Callable[[Any], None] | None = None  # instead of frames, with the RigSession
    protocol: str = "mit-v3"
    expect_exit: int = 0
    expect_in_reason: str = ""
    spread_s: float = 0.0  # send the frames evenly over this time


CASES: tuple[Case, ...] = (
    Case("rtr", "RTR frames, DLC 8, on motor A's reply id 0x2968 and command id 0x868",
         _frames(v3(0x29, 104, is_remote_frame=True, dlc=8),
                 v3(8, 104, is_remote_frame=True, dlc=8))),
    Case("short", "short payloads: DLC 8 with 3 bytes and DLC 0 on 0x2968, DLC 3 on 0x2969, "
         "DLC 3 on the command id 0x869",
         _frames(v3(0x29, 104, b"\x01\x02\x03", dlc=8, check=False), v3(0x29, 104),
                 v3(0x29, 105, b"\x00\x01\x02"), v3(8, 105, b"\x00\x01\x02"))),
    Case("garbage", "400 random frames (ids, flags, DLC 0-8, any length), none well-formed "
         "for motors 104/105", _garbage),
    Case("flood", "5000 well-formed frames of other nodes (ids 1-99) in 0.25 s", _flood,
         spread_s=0.25),
    Case("duplicates", "573 copies of motor A's reply at its present position", _duplicates),
    Case("origin", "V3 set-origin (mode 5) 0x568 [1] 00 from another node: A re-zeroes",
         _frames(v3(5, 104, b"\x00")), expect_exit=3, expect_in_reason="motor A"),
    Case("servo_mode", "V3 current-mode (mode 1) 0x169 [4] 4 A: D would leave MIT mode",
         _frames(v3(1, 105, (4000).to_bytes(4, "big", signed=True))), expect_exit=3,
         expect_in_reason="motor D"),
    Case("foreign_mit", "a MIT command (kp 50) to motor A from another node",
         _frames(v3(8, 104, bytes.fromhex("19a0007fff7ff7ff"))), expect_exit=3,
         expect_in_reason="motor A"),
    Case("forged_reply", "a well-formed reply of A 1.5 rad from its position", _forged,
         expect_exit=3, expect_in_reason="motor A (CAN ID 104): position jumped"),
    Case("rezero", "motor A re-zeroes with no frame on the bus (its position jumps)",
         action=_rezero, expect_exit=3, expect_in_reason="motor A (CAN ID 104): position jumped"),
    Case("unplugged", "the CAN adapter is unplugged: nothing can be sent any more",
         action=_unplug, expect_exit=3, expect_in_reason="SAFE STATE NOT REACHED: motors A, D"),
    Case("legacy_rtr", "legacy: RTR frames, DLC 8, on the reply id 0 and A's id 0x068",
         _frames(legacy(0, is_remote_frame=True, dlc=8),
                 legacy(104, is_remote_frame=True, dlc=8)), protocol="mit-legacy"),
    Case("legacy_zero", "legacy: set-zero FE to motor A from another node",
         _frames(legacy(104, bytes.fromhex("fffffffffffffffe"))), protocol="mit-legacy",
         expect_exit=3, expect_in_reason="motor A"),
    Case("legacy_exit", "legacy: exit motor mode FD to motor D from another node",
         _frames(legacy(105, bytes.fromhex("fffffffffffffffd"))), protocol="mit-legacy",
         expect_exit=3, expect_in_reason="motor D"),
)  # fmt: skip
BY_NAME = {case.name: case for case in CASES}


@dataclass
class Injection:
    """A run with a case injected, and what came of it."""

    case: Case
    result: RunResult
    log: BenchLog
    sim: Any
    injected_ns: int | None
    frames: list[can.Message]  # the frames the other node sent
    errors: list[BaseException] = field(default_factory=list)

    def last_frames(self) -> dict[str, str]:
        """The last frame each twin received, as ``kind data_hex``."""
        out = {}
        for joint, twin in self.sim.twins.items():
            last = twin.last_frame()
            out[joint] = "nothing" if last is None else f"{last.kind} {last.data_hex}"
        return out

    def _first_after(self, topic: str, column: str, values: tuple[Any, ...]) -> int | None:
        if self.injected_ns is None or topic not in self.log.channels:
            return None
        table = self.log.table(topic)
        rows = table[(table["log_time_ns"] >= self.injected_ns) & table[column].isin(values)]
        return None if rows.empty else int(rows["log_time_ns"].min())

    def fault_s(self) -> float | None:
        """Injection to the first error event in the log (None: nothing was flagged)."""
        first = self._first_after("/run/event", "level", ("error",))
        return None if first is None else (first - self.injected_ns) / 1e9  # type: ignore[operator]

    def safe_s(self) -> float | None:
        """Injection until every motor had been sent its safe sequence (None: not all were)."""
        times = []
        for motor in MOTOR_IDS:
            first = self._first_after(f"/motor/{motor}/command", "kind", ("disable",))
            if first is None:
                return None
            times.append(first)
        return (max(times) - self.injected_ns) / 1e9  # type: ignore[operator]

    def ignored(self) -> dict[str, int]:
        """Frames the rig's dispatcher ignored, by reason (the one bus of the simulated rig)."""
        import json

        record = self.log.metadata.get("benchrig.can", {})
        return dict(json.loads(next(iter(record.values())))["ignored"]) if record else {}


def _rig(protocol: str, folder: Path) -> Any:
    if protocol == "mit-v3":
        return load_rig(None)
    text = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()
    path = folder / "legacy-rig.yaml"
    path.write_text(text.replace("protocol: mit-v3", "protocol: mit-legacy"))
    return load_rig(path)


def inject(case: Case, out_dir: Path, protocol_path: Path = HOLD_PULL) -> Injection:
    """Run ``protocol_path`` on the simulated rig and inject ``case`` during the first hold."""
    protocol = load_protocol(protocol_path)
    rig = _rig(case.protocol, out_dir)
    plan = make_plan(protocol, rig)
    box: dict[str, Any] = {"frames": [], "errors": []}
    threads: list[threading.Thread] = []

    def send() -> None:
        session = box["session"]
        try:
            time.sleep(INJECT_AFTER_S)
            box["injected_ns"] = time.time_ns()
            if case.action is not None:
                case.action(session)
                return
            frames = case.frames(session)
            bus = can.Bus(interface="virtual", channel=session.sim.can_channel)
            try:
                pause = case.spread_s / max(len(frames), 1)
                start = time.perf_counter()
                for i, frame in enumerate(frames):
                    bus.send(frame)
                    box["frames"].append(frame)
                    if pause:
                        delay = start + (i + 1) * pause - time.perf_counter()
                        if delay > 0:
                            time.sleep(delay)
            finally:
                bus.shutdown()
        except BaseException as err:  # the test reports it
            box["errors"].append(err)

    def on_step(step: Any) -> None:
        if step.kind == "hold" and not threads:
            thread = threading.Thread(target=send, name="test-injector")
            threads.append(thread)
            thread.start()

    def on_session(session: Any) -> None:
        box["session"] = session

    result = run_plan(
        plan,
        protocol,
        rig,
        lambda text, action: "yes",
        RunOptions(out_dir=out_dir, on_step=on_step, on_session=on_session),
    )
    for thread in threads:
        thread.join(10.0)
    return Injection(
        case,
        result,
        open_log(result.log_path),
        box["session"].sim,
        box.get("injected_ns"),
        box["frames"],
        box["errors"],
    )


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value * 1000:.1f} ms"


def main(argv: list[str]) -> int:
    """Run every case on a protocol (quick_pull by default) and print the Markdown table."""
    protocol = Path(argv[0]) if argv else QUICK_PULL
    print(f"protocol: {protocol}")
    print(
        "| case | outcome | exit | last frame A | last frame D | flagged after "
        "| both safe after | ignored by reason |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for case in CASES:
        with tempfile.TemporaryDirectory() as folder:
            started = time.monotonic()
            run = inject(case, Path(folder), protocol)
            wall = time.monotonic() - started
            last = run.last_frames()
            ignored = ", ".join(f"{k} {v}" for k, v in sorted(run.ignored().items())) or "-"
            aborted = run.result.exit_code != 0
            safe = _ms(run.safe_s()) if aborted else "at the run's end"
            print(
                f"| {case.name}: {case.what} | {run.result.outcome} | {run.result.exit_code} "
                f"| {last['A']} | {last['D']} | {_ms(run.fault_s())} | {safe} | {ignored} |",
                flush=True,
            )
            print(f"<!-- {case.name}: {run.result.reason} ({wall:.1f} s) -->", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

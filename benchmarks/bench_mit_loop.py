"""The control loop at 1 kHz with two motors, as a run drives it, against the bare timer.

The loop is the run's own: ``benchrig.runner.streamer.Streamer`` commanding both motors of the
simulated rig (AK60-6 twins on a virtual CAN bus in this process, as ``benchrig run`` has them;
the drivers, dispatcher and taps of ``build_bench``), every frame, command and state going to a
``Recorder`` writing the log, at 1 kHz, a slow sine on each motor's position. The baseline is
the bare timer: the same pacing with no work, on a thread of its own set up like the control
thread. The two alternate in 1 s blocks (five each, which of the two goes first alternating too;
``--quick``: two) so that both see the same machine, in two conditions:
``quiet`` (whatever else runs on this shared machine) and ``busy`` (two processes spinning on
the CPU beside it, as a viewer and a browser would on a bench PC).

Figures per condition (``python benchmarks/run.py --only mit_loop``):
- ``<cond>_loop_period_error_p99_ms`` and ``<cond>_bare_period_error_p99_ms``: the 99th
  percentile of |period - 1 ms| between successive cycle starts (the loop's: the send stamps
  of the first motor's command frames, as the log has them; the bare timer's: its wake-ups), and
  ``<cond>_loop_vs_bare_p99_ratio`` (target <= 1.2);
- ``<cond>_loop_skipped_slots`` and ``<cond>_bare_skipped_slots``: slots of the 1 ms grid that
  had no cycle start (target: the loop no more than the bare timer);
- ``<cond>_loop_rate_hz``, ``<cond>_missed_replies`` (replies that missed the 50 ms timeout);
- ``<cond>_loop_cpu_cores``: the process's CPU during the loop's blocks by thread (from
  ``/proc/self/task``, in cores: 1.0 is one core busy), with ``total``;
- ``<cond>_loop_cpu_us_per_cycle`` and ``<cond>_bare_cpu_us_per_cycle``: the CPU the loop's
  thread (the bare timer's) used per cycle, in µs: the work of a cycle on top of the Pacer's
  sleep and spin, which the two share;
- ``<cond>_loop_run_queue_wait_ms_per_s`` and ``<cond>_bare_run_queue_wait_ms_per_s``: how
  long the loop's thread (the bare timer's) waited runnable for a CPU, per second (the
  kernel's schedstat): CPU contention, as against waiting for the GIL;
- ``<cond>_twin_cpu_cores``: the CPU the simulated hardware (the twins) took during the loop's
  blocks, and ``<cond>_bare_beside_twin_load_skipped_slots`` and ``..._period_error_p99_ms``:
  the bare timer again, beside a process taking that much CPU in 1 ms beats (after each loop
  block): on these two cores the simulated hardware competes with the loop, as a real motor
  does not, and these figures say how much of the gap to the bare timer that alone makes;
- ``load_avg_1min_start``/``_middle``/``_end``: the machine's load average around each part;
- ``target_met``: both targets in both conditions.

The same figures prefixed ``room_`` measure the other arrangement (``room_target_met``): the
twins and their world in a process of their own (``benchrig.sim.host.SimRoom``), reached over
the inter-process CAN wire (``benchrig.devices.unix_can``) and the ptys, as hardware is. In the
benchmark's process then: the streamer, the drivers, the dispatcher, the recorder, the scale and
stage drivers; in the child: the world, the motor, scale and ESP32 twins. ``benchrig run`` uses
the first arrangement (twins in its process), so the unprefixed figures are the run's.
The machine is shared: figures move by tens of percent from run to run; the ratios, measured
in the same run under the same conditions, are what to compare.
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchrig.devices import MitCommand
from benchrig.protocol import load_rig
from benchrig.record import Recorder
from benchrig.runner.programs import Setpoint
from benchrig.runner.rigs import open_rig
from benchrig.runner.streamer import Streamer
from benchrig.sim.host import SimRoom

RATE_HZ = 1000.0
PERIOD_S = 1.0 / RATE_HZ
BLOCK_S = 1.0
BUSY_PROCESSES = 2


@dataclass
class _Sine:
    """A slow sine on each motor's position (a program): the two motors in opposite phase."""

    centre_rad: dict[str, float]
    first: str
    duration_s: float = 0.0

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        sign = 1.0 if motor == self.first else -1.0
        target = self.centre_rad[motor] + sign * 0.05 * math.sin(2 * math.pi * 0.5 * t_s)
        return Setpoint(MitCommand(position_rad=target, kp=5.0, kd=0.1))


def _command_send_times(motor: Any, starts: list[float]) -> Any:
    """A TX listener noting the send stamp of each command frame to ``motor`` (the frame's
    own stamp, set as it went on the bus, as the log has it): when each cycle starts, as the
    motor sees it. Returns the listener (to remove it)."""
    command_id = motor.codec.encode_command(motor.motor_id, MitCommand()).arbitration_id

    def listener(msg: Any) -> None:
        if msg.arbitration_id == command_id:
            starts.append(msg.timestamp)

    motor.dispatcher.bus.add_tx_listener(listener)
    return listener


def _run_queue_wait_s(native_id: int | None) -> float:
    """How long a thread of this process has waited runnable for a CPU so far (s), from the
    kernel's ``/proc/self/task/<tid>/schedstat`` (0 where there is none)."""
    try:
        with open(f"/proc/self/task/{native_id}/schedstat") as stat:
            return int(stat.read().split()[1]) / 1e9
    except (OSError, IndexError, ValueError):
        return 0.0


def _bare_block(seconds: float, waited: list[float], used: list[float]) -> list[float]:
    """The bare timer: the streamer's pacing with no work, on a fresh thread set up like the
    control thread; its wake-up times (its run-queue wait is appended to ``waited``, the CPU
    seconds it used to ``used``)."""
    starts: list[float] = []

    def body() -> None:
        before = _run_queue_wait_s(threading.get_native_id())
        cpu = time.thread_time()
        try:
            paced()
        finally:
            used.append(time.thread_time() - cpu)
            waited.append(_run_queue_wait_s(threading.get_native_id()) - before)

    def paced() -> None:
        try:  # the control thread's setup, where this version has one
            from benchrig.devices.timing import Pacer
        except ImportError:
            Pacer = None  # noqa: N806
        if Pacer is not None:
            pacer = Pacer(PERIOD_S)
            end = time.perf_counter() + seconds
            while time.perf_counter() < end:
                pacer.wait()
                starts.append(time.perf_counter())
            return
        from benchrig.devices.timing import sleep_until

        next_t = time.perf_counter()
        end = next_t + seconds
        while next_t < end:
            next_t += PERIOD_S
            late = sleep_until(next_t)
            starts.append(time.perf_counter())
            if late > PERIOD_S:  # the streamer's rule before: fell behind, start again from now
                next_t = time.perf_counter()

    thread = threading.Thread(target=body, name="bare-timer")
    thread.start()
    thread.join()
    return starts


def _thread_cpu_s() -> dict[str, float]:
    """CPU seconds (user + system) used so far by each live thread of this process, by name
    (threads of one name summed: python-can's and ours are named after their job)."""
    names = {str(t.native_id): t.name for t in threading.enumerate()}
    tick = os.sysconf("SC_CLK_TCK")
    used: dict[str, float] = {}
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as stat:
                fields = stat.read().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended meanwhile
            continue
        name = names.get(tid, "main" if tid == str(os.getpid()) else "other")
        name = "benchrig-can-rx" if name.startswith("benchrig-can-rx") else name
        used[name] = used.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return used


def _loop_block(motors: dict[str, Any], centre: dict[str, float], seconds: float) -> tuple:
    """One block of the run's streamer; its cycle starts, the replies it missed, the CPU
    seconds each thread used meanwhile, the loop thread's run-queue wait and its cycles."""
    starts: list[float] = []
    first = next(iter(motors))
    streamer = Streamer(motors, RATE_HZ)
    streamer.set_program(_Sine(centre, first))
    listener = _command_send_times(motors[first], starts)
    before = _thread_cpu_s()
    streamer.start()
    tid = streamer._thread.native_id
    waited = _run_queue_wait_s(tid)
    try:
        streamer.wait(seconds)
        during = _thread_cpu_s()
        waited = _run_queue_wait_s(tid) - waited
    finally:
        streamer.stop()
        motors[first].dispatcher.bus.remove_tx_listener(listener)
    streamer.check()
    cpu = {name: used - before.get(name, 0.0) for name, used in during.items()}
    return starts, sum(streamer.missed_total.values()), cpu, waited, streamer.cycles


def _figures(blocks: list[list[float]]) -> dict[str, float]:
    """Period error p99 and skipped slots over blocks of wake-up times."""
    errors: list[np.ndarray] = []
    skipped = cycles = 0
    span = 0.0
    for starts in blocks:
        t = np.asarray(starts)
        if t.size < 2:
            continue
        periods = np.diff(t)
        errors.append(np.abs(periods - PERIOD_S))
        slots = round(float(t[-1] - t[0]) / PERIOD_S) + 1
        skipped += max(0, slots - t.size)
        cycles += t.size - 1
        span += t[-1] - t[0]
    err = np.concatenate(errors)
    return {
        "p99_ms": float(np.percentile(err, 99)) * 1e3,
        "p50_ms": float(np.percentile(err, 50)) * 1e3,
        "max_ms": float(err.max()) * 1e3,
        "skipped": skipped,
        "rate_hz": cycles / span,
    }


#: A process waking on a 1 ms grid and working ``argv[1]`` µs of each: the shape of the CPU the
#: simulated hardware takes (the twins answer each cycle's commands), without the loop.
_TWIN_SHAPED_LOAD = """
import sys, time
work_s = float(sys.argv[1]) * 1e-6
slot = time.perf_counter()
while True:
    slot += 0.001
    wait_s = slot - time.perf_counter()
    if wait_s > 0:
        time.sleep(wait_s)
    done = time.perf_counter() + work_s
    while time.perf_counter() < done:
        pass
"""


@contextlib.contextmanager
def _twin_shaped_load(cores: float) -> Iterator[None]:
    """A process taking ``cores`` of a CPU in 1 ms beats, as the twins did in the loop's
    blocks: the bare timer beside it sees the machine the loop saw, less the loop's own work."""
    work_us = max(0.0, min(cores, 0.9)) * PERIOD_S * 1e6
    proc = subprocess.Popen([sys.executable, "-c", _TWIN_SHAPED_LOAD, f"{work_us:.1f}"])
    try:
        time.sleep(0.2)
        yield
    finally:
        proc.kill()
        proc.wait()


def _process_cpu_s(pid: int | None) -> float:
    """CPU seconds (user + system) another process has used so far (0 where none)."""
    if pid is None:
        return 0.0
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@contextlib.contextmanager
def _busy(count: int) -> Iterator[None]:
    """``count`` processes spinning on the CPU for the duration."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]
    try:
        time.sleep(0.3)
        yield
    finally:
        for proc in procs:
            proc.kill()
        for proc in procs:
            proc.wait()


def _condition(
    name: str, motors: dict[str, Any], blocks: int, twin_pid: int | None
) -> dict[str, Any]:
    centre = {m: motor.state.position_rad for m, motor in motors.items()}
    bare: list[list[float]] = []
    loop: list[list[float]] = []
    loaded: list[list[float]] = []
    twin_s = 0.0
    missed = 0
    cpu: dict[str, float] = {}
    bare_waited: list[float] = []
    bare_used: list[float] = []
    loop_waited = 0.0
    loop_cycles = 0
    for block in range(blocks):
        if block % 2 == 0:
            bare.append(_bare_block(BLOCK_S, bare_waited, bare_used))
        child_before = _process_cpu_s(twin_pid)
        starts, lost, used, waited, cycles = _loop_block(motors, centre, BLOCK_S)
        block_twin_s = _process_cpu_s(twin_pid) - child_before  # the twins in their own process
        block_twin_s += sum(t for thread, t in used.items() if thread.startswith("sim-"))
        twin_s += block_twin_s
        with _twin_shaped_load(block_twin_s / BLOCK_S):
            loaded.append(_bare_block(BLOCK_S, [], []))
        loop.append(starts)
        missed += lost
        loop_waited += waited
        loop_cycles += cycles
        for thread, seconds in used.items():
            cpu[thread] = cpu.get(thread, 0.0) + seconds
        if block % 2 == 1:
            bare.append(_bare_block(BLOCK_S, bare_waited, bare_used))
    b, lo, bl = _figures(bare), _figures(loop), _figures(loaded)
    return {
        f"{name}_twin_cpu_cores": round(twin_s / (blocks * BLOCK_S), 3),
        f"{name}_bare_beside_twin_load_period_error_p99_ms": round(bl["p99_ms"], 3),
        f"{name}_bare_beside_twin_load_skipped_slots": bl["skipped"],
        f"{name}_loop_period_error_p99_ms": round(lo["p99_ms"], 3),
        f"{name}_bare_period_error_p99_ms": round(b["p99_ms"], 3),
        f"{name}_loop_vs_bare_p99_ratio": round(lo["p99_ms"] / b["p99_ms"], 3),
        f"{name}_loop_period_error_p50_ms": round(lo["p50_ms"], 4),
        f"{name}_loop_period_error_max_ms": round(lo["max_ms"], 2),
        f"{name}_bare_period_error_max_ms": round(b["max_ms"], 2),
        f"{name}_loop_skipped_slots": lo["skipped"],
        f"{name}_bare_skipped_slots": b["skipped"],
        f"{name}_loop_rate_hz": round(lo["rate_hz"], 1),
        f"{name}_missed_replies": missed,
        f"{name}_loop_cpu_cores": _cores(cpu, blocks * BLOCK_S),
        f"{name}_loop_cpu_us_per_cycle": round(
            cpu.get("benchrig-streamer", 0.0) / max(loop_cycles, 1) * 1e6, 1
        ),
        f"{name}_bare_cpu_us_per_cycle": round(
            sum(bare_used) / max(sum(len(b) for b in bare), 1) * 1e6, 1
        ),
        f"{name}_loop_run_queue_wait_ms_per_s": round(loop_waited / (blocks * BLOCK_S) * 1e3, 1),
        f"{name}_bare_run_queue_wait_ms_per_s": round(sum(bare_waited) / len(bare_waited) * 1e3, 1),
    }


def _cores(cpu_s: dict[str, float], seconds: float) -> dict[str, float]:
    """CPU seconds by thread over ``seconds`` as cores, busiest first, with the total."""
    cores = {t: round(s / seconds, 3) for t, s in sorted(cpu_s.items(), key=lambda i: -i[1])}
    kept = {t: c for t, c in cores.items() if c >= 0.005}
    return {**kept, "total": round(sum(cpu_s.values()) / seconds, 3)}


def _arrangement(prefix: str, blocks: int, in_process: bool) -> dict[str, Any]:
    """Both conditions on one simulated rig, its twins in this process or in their own."""
    figures: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        recorder = Recorder(Path(tmp) / "loop.mcap")
        recorder.start({"benchrig": {"rig_name": "simulated-bench"}}, [])
        session = open_rig(
            load_rig(None),
            recorder,
            lambda text, action: "yes",  # type: ignore[arg-type]
            [],
            in_process=in_process,
        )
        try:
            motors = session.bench.motors
            for motor in motors.values():
                motor.enable()
            twin_pid = session.sim.pid if isinstance(session.sim, SimRoom) else None
            figures.update(_condition("quiet", motors, blocks, twin_pid))
            with _busy(BUSY_PROCESSES):
                figures.update(_condition("busy", motors, blocks, twin_pid))
        finally:
            session.bench.make_safe()
            session.bench.wait_bus_quiet()  # the last replies routed, as a run does
            session.close()
            recorder.close("completed", "benchmark")
        figures["messages_logged"] = recorder.stats.messages_written
        figures["dropped"] = recorder.stats.dropped_total
    return {f"{prefix}{key}": value for key, value in figures.items()}


def run(quick: bool = False) -> dict[str, object]:
    blocks = 2 if quick else 5
    figures: dict[str, Any] = {"rate_hz": RATE_HZ, "motors": 2, "block_s": BLOCK_S}
    figures["blocks"] = blocks
    figures["load_avg_1min_start"] = os.getloadavg()[0]
    figures.update(_arrangement("", blocks, in_process=True))
    figures["load_avg_1min_middle"] = os.getloadavg()[0]
    figures.update(_arrangement("room_", blocks, in_process=False))
    figures["load_avg_1min_end"] = os.getloadavg()[0]
    figures["target_met"] = all(
        figures[f"{c}_loop_vs_bare_p99_ratio"] <= 1.2
        and figures[f"{c}_loop_skipped_slots"] <= figures[f"{c}_bare_skipped_slots"]
        for c in ("quiet", "busy")
    )
    figures["room_target_met"] = all(
        figures[f"room_{c}_loop_vs_bare_p99_ratio"] <= 1.2
        and figures[f"room_{c}_loop_skipped_slots"] <= figures[f"room_{c}_bare_skipped_slots"]
        for c in ("quiet", "busy")
    )
    return figures


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key}: {value}")

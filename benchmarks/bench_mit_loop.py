"""A 1 kHz MIT control loop with two AK60-6 motors on the firmware twin (virtual CAN).

Each cycle sends one MIT command to each motor (a slow sine on position, kp/kd) and waits for
both replies; a hybrid sleep-then-spin timer (``benchrig.devices.sleep_until``) paces the
cycles. A short overrun starts the next cycle at once; a stall longer than a period skips the
slots it missed instead of bursting to catch up. The garbage collector is paused during the
loop (what a runner's loop does too).
Figures: achieved rate, period p50/p99/max and |period error| p99, command-to-reply latency
p50/p99 (Notifier receipt minus send), replies that missed the 50 ms timeout, skipped slots,
and the same timer with no work as a baseline (a small VM stalls for tens of ms at times).
"""

from __future__ import annotations

import gc
import math
import time

import numpy as np

from benchrig.devices import Ak60Motor, MitCommand, sleep_until
from benchrig.errors import DeviceTimeout
from benchrig.sim import SimulatedBench

RATE_HZ = 1000.0


def _pct(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if values.size else math.nan


def _loop(a: Ak60Motor, d: Ak60Motor, cycles: int, period_s: float) -> dict[str, object]:
    starts: list[float] = []
    latencies: list[float] = []
    missed = skipped = 0
    next_t = time.perf_counter() + 0.01
    for i in range(cycles):
        sleep_until(next_t)
        starts.append(time.perf_counter())
        target = 0.2 * math.sin(2 * math.pi * 0.5 * i * period_s)
        sent = time.monotonic()
        tickets = [
            (m, m.send_command(MitCommand(position_rad=sign * target, kp=20.0, kd=0.5)))
            for m, sign in ((a, 1.0), (d, -1.0))
        ]
        for motor, ticket in tickets:
            try:
                state = motor.wait_reply(ticket)
            except DeviceTimeout:
                missed += 1
                continue
            latencies.append(state.received_monotonic_s - sent)
        next_t += period_s
        late = time.perf_counter() - next_t
        if late > period_s:  # a long stall: drop the slots already gone instead of bursting
            slots = math.floor(late / period_s)
            next_t += slots * period_s
            skipped += slots
    periods = np.diff(np.asarray(starts))
    errors = np.abs(periods - period_s)
    lat = np.asarray(latencies)
    return {
        "achieved_rate_hz": round(len(periods) / (starts[-1] - starts[0]), 1),
        "period_p50_ms": round(_pct(periods, 50) * 1e3, 4),
        "period_p99_ms": round(_pct(periods, 99) * 1e3, 4),
        "period_max_ms": round(float(periods.max()) * 1e3, 4),
        "period_error_p99_ms": round(_pct(errors, 99) * 1e3, 4),
        "latency_p50_ms": round(_pct(lat, 50) * 1e3, 4),
        "latency_p99_ms": round(_pct(lat, 99) * 1e3, 4),
        "missed_replies": missed,
        "skipped_slots": skipped,
    }


def _bare_timer(cycles: int, period_s: float) -> dict[str, float]:
    """The same pacing with no work: what this machine's scheduler allows (the baseline)."""
    starts: list[float] = []
    next_t = time.perf_counter() + 0.01
    for _ in range(cycles):
        sleep_until(next_t)
        starts.append(time.perf_counter())
        next_t += period_s
        late = time.perf_counter() - next_t
        if late > period_s:
            next_t += math.floor(late / period_s) * period_s
    periods = np.diff(np.asarray(starts))
    return {
        "baseline_timer_period_error_p99_ms": round(_pct(np.abs(periods - period_s), 99) * 1e3, 4),
        "baseline_timer_period_max_ms": round(float(periods.max()) * 1e3, 4),
    }


def run(quick: bool = False) -> dict[str, object]:
    duration_s = 1.0 if quick else 5.0
    cycles = round(duration_s * RATE_HZ)
    with SimulatedBench(instant=True) as bench:
        bus = bench.open_bus()
        a = Ak60Motor(bus, 1, name="A")
        d = Ak60Motor(bus, 2, name="D")
        gc_was_enabled = gc.isenabled()
        try:
            a.enable()
            d.enable()
            gc.collect()
            gc.disable()
            figures = _loop(a, d, cycles, 1.0 / RATE_HZ)
            baseline = _bare_timer(cycles, 1.0 / RATE_HZ)
        finally:
            if gc_was_enabled:
                gc.enable()
            a.close()
            d.close()
            bus.shutdown()
        reply_latency_ms = bench.node.reply_latency_s * 1e3
    error_p99 = float(figures["period_error_p99_ms"])  # type: ignore[arg-type]
    target_met = error_p99 < 0.5 and figures["missed_replies"] == 0
    return {
        "cycles": cycles,
        "motors": 2,
        "target_rate_hz": RATE_HZ,
        **figures,
        **baseline,
        "twin_reply_latency_ms": reply_latency_ms,
        "target_met": target_met,
    }


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key}: {value}")

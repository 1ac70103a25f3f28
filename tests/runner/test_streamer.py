"""The command streamer on the motor twins: it never blocks on replies, a host stall costs one
missed reply (not the run), and a motor that stops answering is still found."""

from __future__ import annotations

import os
import subprocess
import time

import pytest

from benchrig.errors import DeviceTimeout
from benchrig.runner.programs import HoldPosition
from benchrig.runner.streamer import Streamer

RATE_HZ = 500.0


@pytest.fixture
def motors(twin_pair):
    """The twins and the two drivers (``twin_pair``)."""
    return twin_pair


def _streamer(pair) -> Streamer:
    here = {m: motor.state.position_rad for m, motor in pair.items()}
    streamer = Streamer(pair, RATE_HZ)
    streamer.set_program(HoldPosition(here, {"A": 5.0, "D": 5.0}, {"A": 0.1, "D": 0.1}))
    return streamer


def test_a_stopped_process_costs_one_missed_reply_not_the_run(motors):
    _, pair = motors
    streamer = _streamer(pair)
    streamer.start()
    try:
        streamer.wait(0.3)
        # The whole process (loop, receive side and twins) stops for 0.4 s: eight reply
        # timeouts of wall time pass with replies nobody could read. Replies come right after.
        subprocess.run(
            ["sh", "-c", f"kill -STOP {os.getpid()}; sleep 0.4; kill -CONT {os.getpid()}"],
            check=True,
        )
        streamer.wait(0.5)
    finally:
        streamer.stop()
    streamer.check()
    assert streamer.running is False or streamer.fault is None
    assert all(n <= 2 for n in streamer.missed_total.values()), streamer.missed_total
    assert streamer.pacer.skipped_slots >= 0.3 * RATE_HZ  # the stall's slots were skipped


def test_a_motor_that_stops_answering_is_found_after_its_reply_timeouts(motors):
    bench, pair = motors
    streamer = _streamer(pair)
    streamer.start()
    try:
        streamer.wait(0.2)
        bench.twins["D"].silent_from_s = bench.world.now_s()
        started = time.monotonic()
        with pytest.raises(DeviceTimeout, match=r"motor D .*stopped answering: 5 commands"):
            streamer.wait(2.0)
        took = time.monotonic() - started
    finally:
        streamer.stop()
    timeout = pair["D"].reply_timeout_s
    assert 5 * timeout - 0.01 <= took < 5 * timeout + 0.5, took
    assert streamer.missed_total["A"] == 0


def test_a_stall_counts_one_missed_reply_and_each_further_one_a_timeout_later(motors):
    """The counting rule itself, on a motor that does not answer, at the times a loop coming
    out of a 0.4 s stall would look (before its receive side has caught up)."""
    bench, pair = motors
    motor = pair["A"]
    bench.twins["A"].silent_from_s = bench.world.now_s()
    streamer = Streamer({"A": motor}, RATE_HZ, missed_replies_max=5)
    sent = time.monotonic()
    ticket = motor.send_command(
        HoldPosition({"A": 0.0}, {"A": 1.0}, {"A": 0.0}).setpoint("A", 0).command
    )
    streamer._unanswered["A"].append((ticket, sent))
    timeout = motor.reply_timeout_s
    counts = []
    for after in (0.4, 0.4 + timeout / 2, 0.4 + timeout, 0.4 + 2 * timeout, 0.4 + 3 * timeout):
        streamer._collect("A", motor, sent + after)
        counts.append(streamer.missed["A"])
    assert counts == [1, 1, 2, 3, 4]
    with pytest.raises(DeviceTimeout, match="stopped answering"):
        streamer._collect("A", motor, sent + 0.4 + 4 * timeout + 1e-6)

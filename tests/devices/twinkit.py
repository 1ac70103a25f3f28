"""Helpers of the device tests on the twin bus: waiting for a condition, for the bus to drain,
and what the twin received last."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from benchrig.devices import codec_for

PROTOCOLS = ("mit-v3", "mit-legacy")


def wait_until(condition: Callable[[], object], timeout_s: float = 5.0) -> None:
    """Poll ``condition`` until it holds (a generous deadline: the machine is shared)."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out waiting"
        time.sleep(0.002)


def settled(bench: Any) -> None:
    """Wait until the twins have taken every frame sent so far."""
    time.sleep(0.01)
    wait_until(bench.node.bus.queue.empty)  # the node's virtual rx queue
    time.sleep(0.005)


def last_is_safe(bench: Any, protocol: str, joint: str, motor_id: int) -> bool:
    """True when the last frame the twin of ``joint`` received ends its safe sequence."""
    safe = codec_for(protocol).disable_frames(motor_id)[-1]
    last = bench.twins[joint].last_frame()
    return last is not None and last.data_hex == bytes(safe.data).hex()

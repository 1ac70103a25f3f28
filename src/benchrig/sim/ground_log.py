"""What the rail's carriage saw, written to the run's log: ``/sim/ground`` and rail events.

A real bench would need a carriage encoder and a load cell under the rail for this; the twin
knows it, and says so: the topic is the simulation's own, marked by its name, and its events come
from source ``sim.ground``. The report counts slips from it where a log has it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from benchrig.sim.ground import GroundEvent, GroundReading
from benchrig.sim.world import SimWorld

#: ``write(topic, message, log_time_ns)``: the run's sink.
Writer = Callable[[str, dict[str, Any], int | None], None]

GROUND_TOPIC = "/sim/ground"
EVENT_TOPIC = "/run/event"
EVENT_SOURCE = "sim.ground"


def ground_topic(leg: str = "") -> str:
    """``/sim/ground`` of a one-leg bench, ``/sim/<leg>/ground`` of one leg of several."""
    return f"/sim/{leg}/ground" if leg else GROUND_TOPIC


#: Rail readings per second in the log.
RATE_HZ = 50.0


class GroundLog:
    """A thread writing the rail's readings at ``rate_hz`` and its events as they happen."""

    def __init__(
        self, world: SimWorld, write: Writer, rate_hz: float = RATE_HZ, leg: str = ""
    ) -> None:
        self.world = world
        self.topic = ground_topic(leg)
        self.source = EVENT_SOURCE + (f".{leg}" if leg else "")
        self.write = write
        self.period_s = 1.0 / rate_hz
        self.written = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sim-ground-log", daemon=True)

    def start(self) -> None:
        """Start writing."""
        if not self._thread.is_alive():
            self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            self.flush()

    def flush(self) -> None:
        """Write the rail's reading now and the events since the last flush."""
        got = self.world.ground_reading()
        if got is None:
            return
        reading, events = got
        now_ns = time.time_ns()
        for event in events:
            self._event(event, reading, now_ns)
        self.write(self.topic, reading.message(), now_ns)
        self.written += 1

    def _event(self, event: GroundEvent, now: GroundReading, now_ns: int) -> None:
        at_ns = now_ns - round((now.time_s - event.t_s) * 1e9)
        level = "warning" if event.kind == "slip" else "info"
        message = {"level": level, "source": self.source, "message": event.message}
        self.write(EVENT_TOPIC, message, at_ns)

    def close(self) -> None:
        """Stop the thread after a last flush (safe to call twice)."""
        if self._stop.is_set():
            return
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.flush()

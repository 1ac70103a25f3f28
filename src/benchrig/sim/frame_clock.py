"""When the twin's world is integrated to: the motors' frames set its time while they come.

A real motor obeys a CAN frame within microseconds of its arrival. The twins answer from a thread
of the runner's own process, which a loaded host can leave 100 ms and more behind the bus (on the
2-core VM the biped's twins fell 140 ms behind the command stream in its drag). A twin that
obeyed each frame when its thread got to it would move its leg along the commanded path that
much late, and then take the queued commands in a burst. So each frame takes effect at the
moment it reached its motor (its bus time), however late the thread handles it; and while frames
keep coming, whatever else looks at the world (the rail's log, the scale, the ESP32) sees it as
of the last frame, so that no reader integrates it past frames still queued for the motors.
"""

from __future__ import annotations

import time

#: Without a frame for this long (wall time: no command stream), the wall clock moves the world.
FRAME_HOLD_S = 0.25
#: A frame whose bus time is further back than this is taken as arriving now (a frame built by
#: hand, with no bus time).
FRAME_AGE_MAX_S = 2.0


def frame_time(clock_now_s: float, bus_timestamp_s: float) -> float | None:
    """The world-clock time at which a frame stamped ``bus_timestamp_s`` (the bus's
    ``time.time()``) reached its motor; None when it has no usable stamp."""
    age_s = time.time() - bus_timestamp_s
    if not 0.0 <= age_s <= FRAME_AGE_MAX_S:
        return None
    return clock_now_s - age_s


class FrameClock:
    """The time a world's next integration ends at: a frame's own time for the motor obeying
    it, the last frame's for every other look while frames come, now otherwise."""

    def __init__(self) -> None:
        self._frame_s: float | None = None  # world clock of the last frame obeyed
        self._seen_s = 0.0  # world clock when it was obeyed

    def target(self, now_s: float, frame_s: float | None = None) -> float:
        """Where to integrate to, at ``now_s``, for a frame of time ``frame_s`` (None: a look
        at the world that is no frame)."""
        if frame_s is not None:
            at = min(frame_s, now_s)
            if self._frame_s is None or at > self._frame_s:
                self._frame_s = at
            self._seen_s = now_s
            return at
        if self._frame_s is not None and now_s - self._seen_s <= FRAME_HOLD_S:
            return self._frame_s
        return now_s

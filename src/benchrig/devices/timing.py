"""A precise wait for control loops: sleep most of the way, then spin the last stretch.

``time.sleep`` on Linux overshoots by 50-100 µs or more under load; spinning the final
``spin_s`` keeps a 1 kHz loop's period error well under 0.5 ms without burning a whole core.
The spin holds the GIL (``time.sleep(0)`` alone costs ~80 µs on a small VM), so call it when
the replies are in: while spinning, other Python threads wait.
"""

from __future__ import annotations

import time

DEFAULT_SPIN_S = 0.0004


def sleep_until(deadline_s: float, *, spin_s: float = DEFAULT_SPIN_S) -> float:
    """Wait until ``time.perf_counter() >= deadline_s``; return how late it woke (s)."""
    remaining = deadline_s - time.perf_counter()
    if remaining > spin_s:
        time.sleep(remaining - spin_s)
    while True:
        now = time.perf_counter()
        if now >= deadline_s:
            return now - deadline_s

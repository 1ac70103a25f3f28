"""A precise wait for control loops: sleep most of the way, then spin the last stretch.

``time.sleep`` on Linux overshoots by the thread's timer slack (50 µs by default) plus the
scheduler's wake-up delay; :func:`tighten_timer_slack` sets the calling thread's slack to 1 ns,
and spinning the final ``spin_s`` absorbs the rest, which keeps a 1 kHz loop's period error
well under 0.5 ms on a quiet machine without burning a whole core. The spin holds the GIL
(``time.sleep(0)`` alone costs ~80 µs on a small VM), so call it when the replies are in: while
spinning, other Python threads wait. :class:`Pacer` is the loop's clock: one slot per period,
slots already gone after a stall are skipped (counted) instead of bursting to catch up.
"""

from __future__ import annotations

import ctypes
import math
import sys
import time
from collections.abc import Callable

DEFAULT_SPIN_S = 0.0003
_PR_SET_TIMERSLACK = 29


def sleep_until(
    deadline_s: float,
    *,
    spin_s: float = DEFAULT_SPIN_S,
    before_spin: Callable[[float], object] | None = None,
) -> float:
    """Wait until ``time.perf_counter() >= deadline_s``; return how late it woke (s).
    ``before_spin(deadline_s)`` runs once the sleep is over, in the stretch that would be spun
    anyway (short work due before the deadline, such as reading what came in)."""
    remaining = deadline_s - time.perf_counter()
    if remaining > spin_s:
        time.sleep(remaining - spin_s)
    if before_spin is not None:
        before_spin(deadline_s)
    while True:
        now = time.perf_counter()
        if now >= deadline_s:
            return now - deadline_s


def tighten_timer_slack() -> bool:
    """Make the calling thread's sleeps end on time (Linux timer slack 1 ns instead of 50 µs);
    True if it took effect (elsewhere it does nothing and says False)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


class Pacer:
    """The clock of a periodic loop: :meth:`wait` returns at the start of the next slot.

    Slots are ``period_s`` apart from the first call on. A cycle that overran by less than a
    period starts the next one at once (the phase is kept); after a stall longer than a period
    the slots already gone are skipped and counted in ``skipped_slots`` (never a burst). Call
    :meth:`wait` from the loop's own thread, which it sets up on first use (timer slack).
    """

    def __init__(self, period_s: float, *, spin_s: float = DEFAULT_SPIN_S) -> None:
        if not period_s > 0:
            raise ValueError(f"period must be > 0 s, got {period_s!r}")
        self.period_s = period_s
        self.spin_s = spin_s
        self.skipped_slots = 0
        self.late_cycles = 0
        self._next_s: float | None = None

    def wait(self, before_spin: Callable[[float], object] | None = None) -> float:
        """Sleep until the next slot; how late it woke (s). ``before_spin``: short work done
        in the last ``spin_s`` before the slot instead of spinning (see :func:`sleep_until`)."""
        if self._next_s is None:
            tighten_timer_slack()
            self._next_s = time.perf_counter()
        self._next_s += self.period_s
        late = sleep_until(self._next_s, spin_s=self.spin_s, before_spin=before_spin)
        if late > self.period_s:  # a stall: drop the slots already gone, keep the phase
            slots = math.floor(late / self.period_s)
            self._next_s += slots * self.period_s
            self.skipped_slots += slots
            self.late_cycles += 1
        return late

"""A bound on how long a current is held while a person is asked something (thermal).

While a prompt waits with current flowing, a guard thread counts down what is left of the rig's
``limits.hold_while_prompting`` for this hold (the time already spent waiting at its earlier
prompts counts); when it runs out the guard ramps the current down (the
command stream keeps streaming, only its program changes), tells the person, and logs it. The
step thread, once answered, finds ``expired_ns`` set and carries on at zero current.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from benchrig.runner.operator import Notices
from benchrig.runner.programs import CurrentRamp
from benchrig.runner.streamer import Streamer

log = logging.getLogger(__name__)


class HoldGuard:
    """Ramps the held current down after ``limit_s`` unless stopped first (a context manager)."""

    def __init__(
        self,
        streamer: Streamer,
        ramp_down: CurrentRamp,
        limit_s: float,
        notice: str,
        on_expired: Callable[[], None],
    ) -> None:
        self.streamer = streamer
        self.ramp_down = ramp_down
        self.limit_s = limit_s
        self.notice = notice
        self.on_expired = on_expired
        #: Where the person hears of it (the prompt's notices), set before the guard starts.
        self.notices: Notices | None = None
        #: When the ramp down started (time.time_ns), None while the hold lasts.
        self.expired_ns: int | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="benchrig-hold-guard", daemon=True)

    def __enter__(self) -> HoldGuard:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        if self._stop.wait(self.limit_s):
            return
        self.expired_ns = time.time_ns()
        self.streamer.set_program(self.ramp_down)
        if self.notices is not None:
            self.notices.post(self.notice)
        try:
            self.on_expired()
        except Exception:  # telling the person must not undo the ramp down
            log.exception("reporting the hold limit failed")

"""The safe state at the end of every run: sent to every motor, retried, verified, reported.

Whatever ended the run (the last step, a fault, Ctrl-C, SIGTERM, a dead receive path), each
motor gets its variant's safe sequence (V3: the zero-torque MIT frame ``00 00 00 7F FF 7F F7 FF``;
legacy: zero command, then exit motor mode), retried straight on the interface if the bus
wrapper fails, and the run is told whether the last frames every motor was sent are that
sequence. Signals wait while this runs: a second Ctrl-C must not cut the safe state short.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from benchrig.devices import Ak60Motor, SafeState, make_safe_together

log = logging.getLogger(__name__)

#: How long each motor's reply to the safe sequence is waited for (it is not required).
ACK_TIMEOUT_S = 0.05
#: Tries per motor: through the bus wrapper once, then straight on the interface.
ATTEMPTS = 3


@dataclass(frozen=True)
class SafeStateReport:
    """The safe sequence of every motor of a bench, and whether each was verified."""

    motors: Mapping[str, SafeState]

    @property
    def verified(self) -> bool:
        """True when every motor's last frames sent are its safe sequence."""
        return all(state.verified for state in self.motors.values())

    def failed(self) -> list[SafeState]:
        """The motors whose safe sequence could not be verified."""
        return [state for state in self.motors.values() if not state.verified]

    def summary(self) -> str:
        """One line per motor, for the log."""
        head = (
            "safe state verified: every motor's last command was its safe sequence"
            if self.verified
            else "SAFE STATE NOT VERIFIED"
        )
        return head + "; " + "; ".join(s.describe() for s in self.motors.values())

    def alarm(self) -> str:
        """The loud line a run's reason starts with when a motor may still be energised."""
        failed = self.failed()
        names = ", ".join(s.name for s in failed)
        which = f"motors {names} may" if len(failed) > 1 else f"motor {names} may"
        details = "; ".join(s.describe() for s in failed)
        return f"SAFE STATE NOT REACHED: {which} still be energised, cut the power ({details})"

    def metadata(self) -> dict[str, str]:
        """The ``benchrig.safe_state`` metadata record (strings only)."""
        record = {"verified": "true" if self.verified else "false"}
        record.update({name: state.describe() for name, state in self.motors.items()})
        return record


def make_motors_safe(
    motors: Mapping[str, Ak60Motor],
    *,
    attempts: int = ATTEMPTS,
    ack_timeout_s: float | None = ACK_TIMEOUT_S,
) -> SafeStateReport:
    """Send every motor its safe sequence (every first try before any retry) and verify it;
    never raises (a driver that does anyway leaves every motor reported as not verified)."""
    names = list(motors)
    try:
        states = make_safe_together(
            [motors[name] for name in names], attempts=attempts, ack_timeout_s=ack_timeout_s
        )
    except Exception as err:
        log.exception("the safe sequence failed")
        states = [
            SafeState(
                name=name,
                motor_id=motors[name].motor_id,
                protocol=motors[name].protocol,
                verified=False,
                last_frames=(),
                path="none",
                attempts=0,
                errors=(f"{type(err).__name__}: {err}",),
            )
            for name in names
        ]
    return SafeStateReport(dict(zip(names, states, strict=True)))


@contextlib.contextmanager
def signals_deferred() -> Iterator[list[int]]:
    """Hold SIGINT and SIGTERM until the block ends (main thread only): the safe state and
    the closing of the log run to their end. Yields the signals that arrived meanwhile."""
    arrived: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield arrived
        return

    def note(signum: int, frame: Any) -> None:
        arrived.append(signum)
        log.warning("signal %d while making the rig safe: finishing that first", signum)

    previous = {sig: signal.signal(sig, note) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield arrived
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)

"""The words of the runner's prompts: where in the protocol, what to do, what to answer.

Every prompt names the configuration and the repeat (k of n), says what to do, and what is
expected back: Enter or ``y`` once done, or a scale reading (a number with kg, N or lb).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from benchrig.devices.scale import TYPED_UNITS_TEXT

#: How a confirmation is answered, said at the end of every confirmation prompt.
CONFIRM_HINT = "When done: press Enter or type y. Ctrl-C stops the run (currents ramped down)."
#: The words a reading prompt takes besides a value.
UNDO, SKIP = "undo", "skip"


@dataclass(frozen=True)
class Where:
    """Where in the protocol a prompt is: the configuration and its repeat (0-based), of how
    many."""

    configuration: str
    repeat: int | None
    repeats: int

    def __str__(self) -> str:
        if self.repeat is None:
            return self.configuration
        return f"{self.configuration} · repeat {self.repeat + 1} of {self.repeats}"


def confirmation(where: Where, instruction: str) -> str:
    """A prompt asking the person to do something and confirm."""
    return f"[{where}] {instruction.rstrip('.')}.\n{CONFIRM_HINT}"


def held_currents(currents_a: Mapping[str, float]) -> str:
    """``A +1.00 A, D -1.00 A``, or "" when no current flows."""
    if all(abs(v) < 1e-9 for v in currents_a.values()):
        return ""
    return ", ".join(f"{m} {v:+.2f} A" for m, v in currents_a.items())


def reading(
    where: Where, k: int, n: int, *, peak: bool, unit: str, held: str, problem: str = ""
) -> str:
    """A prompt asking for reading ``k`` of ``n`` off the crane scale's display."""
    what = (
        "Read the PEAK-HOLD value on the crane scale's display"
        if peak
        else "Read the crane scale's display once it has settled"
    )
    current = f" (current held: {held})" if held else ""
    lines = [
        f"[{where} · reading {k} of {n}] {what} and type it{current}.",
        f"Expected: a number and a unit, {TYPED_UNITS_TEXT} (no unit: {unit}), e.g. 10.6 "
        f"{unit}; '{UNDO}' takes back the last reading of this repeat, '{SKIP}' records this "
        "reading as missing. Ctrl-C stops the run.",
    ]
    if problem:
        lines.insert(0, f"not taken: {problem}")
    return "\n".join(lines)


def hold_limit_notice(limit_s: float, reading_wanted: bool) -> str:
    """What the person is told when the current was ramped down at the hold limit."""
    then = (
        "type the value you read while it was held, or 'skip'"
        if reading_wanted
        else "confirm to go on"
    )
    return (
        f"the current was held {limit_s:g} s waiting for an answer (the rig's "
        f"limits.hold_while_prompting): it has been ramped down to 0 A; {then}"
    )

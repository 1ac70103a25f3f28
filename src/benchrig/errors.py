"""The one exception tree of benchrig; the CLI maps each branch to a message and an exit code.

This module imports nothing of benchrig, so every room (``model`` included) may raise these.
"""

from __future__ import annotations

from collections.abc import Iterable


class BenchrigError(Exception):
    """Root of every error benchrig raises on purpose."""

    exit_code: int = 1


class InputError(BenchrigError):
    """Bad input from a user (arguments, files): nothing has moved; exit code 2."""

    exit_code = 2


class GeometryError(InputError, ValueError):
    """Link lengths that do not describe a buildable five-bar leg."""


class CalibrationError(InputError, ValueError):
    """A motor calibration or torque model that cannot be (direction not +-1, k_t not > 0)."""


class UnreachablePose(InputError, ValueError):
    """A foot target (or joint pair) that the linkage cannot assemble, with the reason."""


class ProtocolError(InputError):
    """A protocol file that does not load or does not plan; carries every problem found."""

    def __init__(self, message: str, problems: list[str] | None = None) -> None:
        super().__init__(message)
        self.problems: list[str] = problems or [message]


class RigError(InputError):
    """A rig file, or a rig that cannot be built from it (missing driver, port, device)."""


class LogError(InputError):
    """An MCAP log that cannot be read as a benchrig log (corrupt, truncated beyond use)."""


class CorruptLog(LogError):
    """The bytes at ``offset`` of an MCAP file are not what the format holds there."""

    def __init__(self, offset: int, problem: str) -> None:
        super().__init__(f"{problem} (at byte {offset})")
        self.offset = offset
        self.problem = problem


class FaultError(BenchrigError):
    """A fault during a run: the hardware was made safe and the run aborted; exit code 3."""

    exit_code = 3


class DeviceError(FaultError):
    """A device reported a fault or behaved outside its protocol."""


class DeviceTimeout(DeviceError, TimeoutError):
    """A device stopped answering within its deadline."""


class LimitError(FaultError, ValueError):
    """A command or a measurement outside a configured limit (value, unit and allowed range)."""


class RunInterrupted(BenchrigError):
    """The operator stopped the run (Ctrl-C, SIGTERM); exit code 130."""

    exit_code = 130


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the choice closest to ``word``, or nothing: the tip of an
    error message about an unknown name."""
    import difflib

    hint = difflib.get_close_matches(word, sorted(choices), n=1)
    return f" (did you mean {hint[0]!r}?)" if hint else ""

"""Who runs the bench with the runner: the questions it asks a person and how they answer.

A :class:`Prompt` carries what to do and what is expected back (a confirmation, or a scale
reading), and two things a waiting prompt polls: ``check`` (raises when the run must stop
waiting, such as a fault of the command stream) and ``notices`` (news for the person, such as a
current ramped down by the hold limit). An :class:`Operator` answers prompts (a terminal, ``--yes``,
the simulated operator, a person rehearsing on the twin); a plain ``ask(text, action) -> str``
function is accepted too and is named "operator" in the log.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

#: What a prompt expects back: Enter or ``y`` once done, or a reading typed off the display.
Expects = Literal["confirm", "reading"]


def _nothing() -> None:
    """The check of a prompt nobody needs to interrupt."""


class Notices:
    """Messages for the person at a prompt, posted from any thread and taken by the prompter."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pending: list[str] = []
        self.posted: list[str] = []

    def post(self, text: str) -> None:
        """Queue ``text`` for the person (kept in ``posted`` too)."""
        with self._lock:
            self._pending.append(text)
            self.posted.append(text)

    def take(self) -> list[str]:
        """The messages posted since the last take."""
        with self._lock:
            taken, self._pending = self._pending, []
            return taken


@dataclass(frozen=True)
class Prompt:
    """One question to whoever runs the bench."""

    text: str  # the whole question: where in the protocol, what to do, what to answer
    action: str | None = None  # clamp | release | set_lengths ... | read_scale [peak] | None
    expects: Expects = "confirm"
    #: What the scale's display shows now, in words (a rehearsal on the twin), else None.
    display: Callable[[], str] | None = None
    #: Raises when the run must stop waiting for the answer (polled while waiting).
    check: Callable[[], None] = _nothing
    notices: Notices = field(default_factory=Notices)


@dataclass(frozen=True)
class Answer:
    """What was answered, and who answered as the log's ``/protocol/prompt`` names them."""

    text: str
    by: str


@runtime_checkable
class Operator(Protocol):
    """Answers prompts: a terminal, ``--yes``, the twin's operator, a person at the twin."""

    def ask(self, prompt: Prompt) -> Answer:
        """Show ``prompt`` (doing its action first, if this operator does actions) and return
        the answer; a confirmation's answer is whatever the operator says once it is done."""
        ...


#: An operator, or a plain ``ask(text, action) -> answer`` function (answered by "operator").
Ask = Operator | Callable[[str, str | None], str]


@dataclass(frozen=True)
class _Answering:
    """A plain ask function as an ``Operator``."""

    function: Callable[[str, str | None], str]
    answered_by: str = "operator"

    def ask(self, prompt: Prompt) -> Answer:
        return Answer(self.function(prompt.text, prompt.action), self.answered_by)


def as_operator(ask: Ask) -> Operator:
    """``ask`` if it is an ``Operator``, else the plain function answered by "operator"."""
    return ask if isinstance(ask, Operator) else _Answering(ask)

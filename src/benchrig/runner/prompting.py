"""Asking a person during a run, and the log of it: when each prompt appeared, when and how it
was answered, and whether the current was ramped down at the hold limit meanwhile.

Every answer (a confirmation, a reading, a rejected entry, an ``undo``, a ``skip``) and every
prompt left unanswered (Ctrl-C) is one ``/protocol/prompt`` message, written at the answer's
time with ``asked_ns`` and ``answered_ns`` inside: the report takes a typed reading's motor
states from that interval.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from benchrig.plan import PlanStep
from benchrig.record import schemas
from benchrig.runner.bench import Sink
from benchrig.runner.hold_guard import HoldGuard
from benchrig.runner.operator import Answer, Operator, Prompt


@dataclass(frozen=True)
class Asked:
    """A prompt and its answer, with when it appeared and when it was answered (ns since the
    epoch) and, if the hold limit ramped the current down meanwhile, when."""

    prompt: Prompt
    answer: Answer
    asked_ns: int
    answered_ns: int
    held_until_ns: int | None


class PromptDesk:
    """Puts prompts to the operator while the command stream runs, and logs every answer.

    ``check`` (the command stream's) is polled by a waiting prompter; the caller checks it
    again once the answer is logged.
    """

    def __init__(self, operator: Operator, sink: Sink, check: Callable[[], None]) -> None:
        self.operator = operator
        self.sink = sink
        self.check = check

    def ask(self, step: PlanStep, prompt: Prompt, guard: HoldGuard | None) -> Asked:
        """The operator's answer to ``prompt``; a prompt left by Ctrl-C, a closed terminal or a
        fault is logged as ``interrupted`` before the exception goes on."""
        prompt = replace(prompt, check=self.check)
        if guard is not None:
            guard.notices = prompt.notices
        asked_ns = time.time_ns()
        try:
            with guard if guard is not None else contextlib.nullcontext():
                answer = self.operator.ask(prompt)
                answered_ns = time.time_ns()
        except BaseException as err:
            held = guard.expired_ns if guard is not None else None
            self._write(step, prompt, None, (asked_ns, None, held), "interrupted", reason=repr(err))
            raise
        held = guard.expired_ns if guard is not None else None
        return Asked(prompt, answer, asked_ns, answered_ns, held)

    def record(self, step: PlanStep, asked: Asked, outcome: str, **fields: Any) -> None:
        """Log ``asked`` with its ``outcome`` (confirmed, reading, rejected, undo, skipped) and
        any of ``reason``, ``reading`` (k of the step), ``undoes_ns``, ``peak``."""
        times = (asked.asked_ns, asked.answered_ns, asked.held_until_ns)
        self._write(step, asked.prompt, asked.answer, times, outcome, **fields)

    def _write(
        self,
        step: PlanStep,
        prompt: Prompt,
        answer: Answer | None,
        times: tuple[int, int | None, int | None],
        outcome: str,
        **fields: Any,
    ) -> None:
        asked_ns, answered_ns, held_until_ns = times
        message: dict[str, Any] = {
            "text": prompt.text,
            "answer": None if answer is None else answer.text,
            "answered_by": None if answer is None else answer.by,
            "action": prompt.action,
            "expects": prompt.expects,
            "outcome": outcome,
            "reason": None,
            "asked_ns": asked_ns,
            "answered_ns": answered_ns,
            "held_until_ns": held_until_ns,
            "step": step.index,
            "configuration": step.configuration,
            "repeat": step.repeat,
            "reading": None,
            "peak": None,
            "undoes_ns": None,
            **fields,
        }
        self.sink.write(schemas.PROTOCOL_PROMPT, message, log_time_ns=answered_ns)

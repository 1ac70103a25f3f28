"""Readings a person types off the crane scale's display, for one ``sample_scale`` step.

Each reading is asked on its own prompt (configuration, repeat k of n, reading k of n, the
current held, what to type). A bad entry is asked again with the reason; ``undo`` takes back
the step's last reading (or skip) and asks for it again; ``skip`` records the reading as
missing (the report counts it, never invents it). A kept reading is logged as a
``/scale/sample`` and a ``/model/prediction`` at the moment it was answered, and its prompt
record holds when the prompt appeared: the report takes the motor states of that interval.
When the hold limit ramps the current down during a prompt, that reading is still taken (the
person read it while it was held) and no further reading of the step is asked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from benchrig.devices import ManualScale, MotorState, ScaleReading
from benchrig.errors import DeviceError, LimitError
from benchrig.plan import SampleScaleStep
from benchrig.record import schemas
from benchrig.runner import prompts
from benchrig.runner.operator import Prompt
from benchrig.runner.prompting import Asked

if TYPE_CHECKING:
    from benchrig.runner.executor import StepExecutor


@dataclass(frozen=True)
class _Entry:
    """A reading kept (``reading`` set) or skipped (None), and the answer that gave it."""

    reading: ScaleReading | None
    asked: Asked


@dataclass
class TypedSampling:
    """The typed readings of one step, asked one after another."""

    executor: StepExecutor
    step: SampleScaleStep
    scale: ManualScale
    entries: list[_Entry] = field(default_factory=list)
    problem: str = ""
    cut_at_ns: int | None = None  # the hold limit ramped the current down

    @property
    def wanted(self) -> int:
        """How many readings the step asks for."""
        return self.step.params.samples or 1

    def run(self) -> str:
        """Ask until every reading is typed or skipped (or the hold limit cut the step short);
        the step's end detail."""
        while len(self.entries) < self.wanted:
            asked, states = self._ask(len(self.entries) + 1)
            self._take(asked, states)
            self.executor.streamer.check()
            if asked.held_until_ns is not None:
                self.cut_at_ns = asked.held_until_ns
            if self.cut_at_ns is not None and self.problem == "":
                break  # the current is down: nothing further can be read
        return self._detail()

    def _ask(self, k: int) -> tuple[Asked, dict[str, MotorState]]:
        """Reading ``k``'s answer, and the motor states when it was given (before anything the
        hold limit does next)."""
        executor, params = self.executor, self.step.params
        text = prompts.reading(
            executor.where(self.step),
            k,
            self.wanted,
            peak=params.peak,
            unit=self.scale.unit,
            held=prompts.held_currents(executor.motor_current_a),
            problem=self.problem,
        )
        action = "read_scale peak" if params.peak else "read_scale"
        guard = executor.hold_guard(reading_wanted=True)
        asked = executor.desk.ask(self.step, Prompt(text, action, "reading"), guard)
        states = executor.latest_states()
        executor.after_prompt(asked)
        return asked, states

    def _take(self, asked: Asked, states: dict[str, MotorState]) -> None:
        """Act on one answer: a reading, ``undo``, ``skip``, or an entry asked again."""
        word = asked.answer.text.strip().lower()
        k = len(self.entries) + 1
        desk, step = self.executor.desk, self.step
        self.problem = ""
        if word == prompts.UNDO:
            self._undo(asked)
            return
        if word == prompts.SKIP:
            desk.record(step, asked, "skipped", reading=k, peak=step.params.peak)
            self.entries.append(_Entry(None, asked))
            return
        try:
            reading = self.scale.parse(asked.answer.text)
            self.executor.check_ceiling(reading)
        except (DeviceError, LimitError) as err:
            self.problem = str(err)
            desk.record(step, asked, "rejected", reading=k, reason=self.problem)
            return
        self.executor.sink.write(
            schemas.SCALE_SAMPLE, reading.as_dict(), log_time_ns=asked.answered_ns
        )
        desk.record(step, asked, "reading", reading=k, peak=step.params.peak)
        self.executor.record_prediction(step, reading, asked.answered_ns, states)
        self.entries.append(_Entry(reading, asked))

    def _undo(self, asked: Asked) -> None:
        desk, step = self.executor.desk, self.step
        if not self.entries:
            self.problem = "nothing to undo: no reading of this repeat's sampling yet"
            desk.record(step, asked, "rejected", reading=1, reason=self.problem)
            return
        taken = self.entries.pop()
        what = taken.reading.raw.strip() if taken.reading is not None else "skip"
        k = len(self.entries) + 1
        desk.record(step, asked, "undo", reading=k, undoes_ns=taken.asked.answered_ns)
        self.problem = f"took back reading {k} ({what!r}): type reading {k} again"

    def _detail(self) -> str:
        kept = [e.reading for e in self.entries if e.reading is not None]
        skipped = sum(1 for e in self.entries if e.reading is None)
        text = f"{len(kept)} of {self.wanted} readings typed"
        if skipped:
            text += f", {skipped} skipped"
        if self.cut_at_ns is not None and len(self.entries) < self.wanted:
            text += f", {self.wanted - len(self.entries)} not asked (hold limit)"
        if kept:
            mean = sum(r.force_n for r in kept) / len(kept)
            text += f", mean {mean:.2f} N"
        return text

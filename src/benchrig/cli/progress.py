"""Progress of `benchrig run`: a bar against the plan's estimate in a terminal, lines elsewhere.

The plan gives every step an estimated duration; progress counts planned seconds done, not steps
(a 20 s walk is not one step in 96), and the time left scales the planned rest by how far the run
is behind or ahead of its plan so far. Without a terminal (CI, a pipe) a line goes to stderr
when the configuration or repeat changes, and at least every ``LINE_EVERY_S`` seconds.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING, Protocol

from rich.console import Console
from rich.progress import BarColumn, Progress, ProgressColumn, Task, TextColumn
from rich.text import Text

if TYPE_CHECKING:
    from benchrig.plan import Plan, PlanStep

#: Without a terminal, a progress line at least this often (s) during a long step.
LINE_EVERY_S = 5.0


def _clock(seconds: float) -> str:
    whole = max(round(seconds), 0)
    return f"{whole // 60}:{whole % 60:02d}"


class PlanClock:
    """Where a run is against its plan: planned seconds done, elapsed and expected time left."""

    def __init__(self, plan: Plan) -> None:
        self.plan_s = max(float(plan.duration_s), 0.0)
        self.steps = len(plan.steps)
        self._done_before: list[float] = []
        total = 0.0
        for step in plan.steps:
            self._done_before.append(total)
            total += max(float(step.duration_s), 0.0)
        self.started = time.monotonic()
        self.planned_done_s = 0.0
        self.steps_done = 0
        self.current: PlanStep | None = None

    def start(self) -> None:
        """The run starts now (the rig is open, the log recording)."""
        self.started = time.monotonic()

    def at(self, step: PlanStep) -> None:
        """``step`` starts: every step before it in plan order is done."""
        self.current = step
        index = min(max(step.index, 0), len(self._done_before))
        self.steps_done = index
        self.planned_done_s = self._done_before[index] if index < len(self._done_before) else 0.0

    @property
    def elapsed_s(self) -> float:
        """Wall time since the run started."""
        return time.monotonic() - self.started

    def describe(self) -> str:
        """``step 12/96, 0:08 of ~0:39 planned, ~0:31 left``."""
        return (
            f"step {self.steps_done + 1}/{self.steps}, {_clock(self.elapsed_s)} of "
            f"~{_clock(self.plan_s)} planned, ~{_clock(self.left_s)} left"
        )

    @property
    def left_s(self) -> float:
        """The planned rest, scaled by the run's pace so far (the plan itself before 2 s)."""
        rest = max(self.plan_s - self.planned_done_s, 0.0)
        if self.planned_done_s < 2.0:
            return max(rest, self.plan_s - self.elapsed_s, 0.0)
        return rest * self.elapsed_s / self.planned_done_s


class _PlanColumn(ProgressColumn):
    """``step 12/96  0:08 of ~0:39 planned, ~0:31 left``."""

    def __init__(self, clock: PlanClock) -> None:
        super().__init__()
        self.clock = clock

    def render(self, task: Task) -> Text:
        return Text(self.clock.describe())


class RunProgress(Protocol):
    """What the run command tells its progress display."""

    def __enter__(self) -> RunProgress: ...

    def __exit__(self, *exc: object) -> None: ...

    def started(self) -> None:
        """The rig is open and the log recording."""

    def step(self, step: PlanStep) -> None:
        """A step starts."""

    def pause(self) -> None:
        """Stop drawing (an operator prompt is shown)."""

    def resume(self) -> None:
        """Draw again."""


def step_text(step: PlanStep) -> str:
    """``baseline #2: ramp_current`` (repeats counted from 1)."""
    repeat = "" if step.repeat is None else f" #{step.repeat + 1}"
    return f"{step.configuration}{repeat}: {step.kind}"


class BarProgress:
    """A transient bar in a terminal, filled by planned seconds done."""

    def __init__(self, plan: Plan, console: Console) -> None:
        self.clock = PlanClock(plan)
        self._bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            _PlanColumn(self.clock),
            console=console,
            transient=True,
        )
        self._task = self._bar.add_task("starting", total=max(self.clock.plan_s, 1e-9))

    def __enter__(self) -> BarProgress:
        self._bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._bar.stop()

    def started(self) -> None:
        """The run's clock starts."""
        self.clock.start()

    def step(self, step: PlanStep) -> None:
        """Move the bar to the start of ``step``."""
        self.clock.at(step)
        self._bar.update(
            self._task, completed=self.clock.planned_done_s, description=step_text(step)
        )

    def pause(self) -> None:
        """Hide the bar while the operator is asked."""
        self._bar.stop()

    def resume(self) -> None:
        """Show the bar again."""
        self._bar.start()


class LineProgress:
    """Progress lines on stderr for logs without a terminal (CI, a pipe): one when the
    configuration or repeat changes, and one at least every ``every_s`` during a long step."""

    def __init__(self, plan: Plan, console: Console, every_s: float = LINE_EVERY_S) -> None:
        self.clock = PlanClock(plan)
        self.console = console
        self.every_s = every_s
        self._group: tuple[object, ...] | None = None
        self._last_line = time.monotonic()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._beat: threading.Thread | None = None

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._beat is not None:
            self._beat.join()

    def started(self) -> None:
        """The run's clock starts, and the heartbeat for long steps."""
        self.clock.start()
        if self._beat is None and self.every_s > 0:
            self._beat = threading.Thread(
                target=self._heartbeat, name="progress-lines", daemon=True
            )
            self._beat.start()

    def step(self, step: PlanStep) -> None:
        """A line when the configuration or repeat changes."""
        with self._lock:
            self.clock.at(step)
            group = (step.configuration, step.repeat)
            if group != self._group:
                self._group = group
                self._line()

    def _heartbeat(self) -> None:
        while not self._stop.wait(min(self.every_s, 1.0)):
            with self._lock:
                if self.clock.current is not None and (
                    time.monotonic() - self._last_line >= self.every_s
                ):
                    self._line()

    def _line(self) -> None:
        self._last_line = time.monotonic()
        current = self.clock.current
        what = step_text(current) if current is not None else "starting"
        self.console.print(
            f"progress: {what}; {self.clock.describe()}",
            markup=False,
            highlight=False,
            soft_wrap=True,
        )

    def pause(self) -> None:
        """Nothing is drawn between lines."""

    def resume(self) -> None:
        """Nothing is drawn between lines."""


def progress_for(plan: Plan, console: Console, err_console: Console) -> BarProgress | LineProgress:
    """A bar where the human output is a terminal, lines on stderr elsewhere."""
    if console.is_terminal:
        return BarProgress(plan, console)
    return LineProgress(plan, err_console)

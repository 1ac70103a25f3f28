"""What `benchrig run` prints around a run: the rig line, the plan, progress, the summary."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from benchrig.cli.output import console
from benchrig.cli.plan_view import steps_table
from benchrig.errors import RigError

if TYPE_CHECKING:
    from benchrig.plan import Plan, PlanStep
    from benchrig.protocol import Loaded, Protocol, Rig
    from benchrig.runner import RunResult
    from benchrig.viz import RerunSink


@dataclass(frozen=True)
class ViewRequest:
    """The Rerun options of `benchrig run`: none of them, the default, means no viewer."""

    spawn: bool = False
    save: Path | None = None
    connect: str | None = None


class TerminalAsk:
    """Operator prompts in the terminal (the live progress display pauses while asking)."""

    answered_by = "operator"

    def __init__(self, progress: Progress | None) -> None:
        self.progress = progress

    def __call__(self, text: str, action: str | None) -> str:
        if self.progress is not None:
            self.progress.stop()
        try:
            hint = " (type the displayed value, e.g. 10.6 kg)" if action == "read_scale" else ""
            return console.input(f"[bold yellow]operator:[/] {text}{hint} [Enter] ") or "ok"
        finally:
            if self.progress is not None:
                self.progress.start()


class YesAsk:
    """``--yes``: every prompt answered yes (simulated rigs, CI)."""

    answered_by = "--yes"

    def __call__(self, text: str, action: str | None) -> str:
        console.print(f"[dim]operator (--yes): {text} -> yes[/]")
        return "yes"


def execute(
    protocol: Path,
    rig: Path | None,
    out: Path,
    *,
    yes: bool,
    sim_faults: list[str],
    dry_run: bool,
    operator: str | None,
    view: ViewRequest | None = None,
) -> int:
    """Load, plan, (run), report; returns the exit code."""
    from benchrig.protocol import load_protocol, load_rig
    from benchrig.protocol.planner import make_plan

    loaded_rig = load_rig(rig)
    spec = loaded_rig.model
    if spec.simulated:
        console.print(
            f"benchrig run: SIMULATED rig {spec.rig!r} ({loaded_rig.path}): twins, no hardware"
        )
    else:
        console.print(f"benchrig run: HARDWARE rig {spec.rig!r} ({loaded_rig.path})")
    loaded = load_protocol(protocol)
    plan = make_plan(loaded, loaded_rig)
    if sim_faults:
        if not spec.simulated:
            raise RigError("--sim-fault is for the simulated rig; this rig is hardware")
        from benchrig.sim import parse_faults

        parse_faults(sim_faults)  # refuse a bad spec before anything starts
    if not spec.simulated and spec.scale.kind == "manual" and yes:
        raise RigError("--yes cannot type the readings of a manual scale: run without --yes")
    console.print(
        f"plan: {len(plan.configurations)} configurations, {len(plan.steps)} steps, "
        f"about {plan.duration_s:.0f} s"
    )
    if dry_run:
        console.print(steps_table(plan))
        return 0
    return _run(
        plan,
        loaded,
        loaded_rig,
        out,
        yes=yes,
        sim_faults=sim_faults,
        operator=operator,
        view=view or ViewRequest(),
    )


def _run(
    plan: Plan,
    loaded: Loaded[Protocol],
    loaded_rig: Loaded[Rig],
    out: Path,
    *,
    yes: bool,
    sim_faults: list[str],
    operator: str | None,
    view: ViewRequest,
) -> int:
    from benchrig.runner import RunOptions, run_plan

    sinks: list[RerunSink] = []
    if view != ViewRequest():  # Rerun is imported only for a view (it takes a second to load)
        from benchrig.viz import RerunSink, ViewerTarget

        target = ViewerTarget.from_cli(view=view.spawn, save=view.save, connect=view.connect)
        sinks = [RerunSink(target, plan=plan)] if target is not None else []

    progress = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not sys.stdout.isatty(),
    )
    task = progress.add_task("starting", total=len(plan.steps))

    def on_step(step: PlanStep) -> None:
        repeat = "" if step.repeat is None else f" #{step.repeat + 1}"
        progress.update(
            task, completed=step.index, description=f"{step.configuration}{repeat}: {step.kind}"
        )

    def on_started(run_dir: Path, simulated: bool) -> None:
        console.print(f"recording to {run_dir}/")

    ask = YesAsk() if yes else TerminalAsk(progress)
    options = RunOptions(
        out_dir=out,
        operator=operator,
        sim_faults=sim_faults,
        on_step=on_step,
        on_started=on_started,
        extra_sinks=sinks,
    )
    try:
        with progress:
            result = run_plan(plan, loaded, loaded_rig, ask, options)
            progress.update(task, completed=result.steps_done)
    finally:
        for sink in sinks:
            _close_view(sink)
    _summary(result)
    if view.save is not None:
        console.print(f"Rerun recording: {view.save}")
    return _report(result)


def _close_view(sink: RerunSink) -> None:
    """Close the live view; a viewer that failed does not change how the run ended."""
    from benchrig.errors import InputError

    try:
        sink.close()
    except InputError as err:
        console.print(f"[yellow]warning:[/] the live view failed: {err}")


def _report(result: RunResult) -> int:
    """The report from the log just closed; the run's own exit code wins when it is not 0."""
    from benchrig.cli.report_cmd import print_summary
    from benchrig.errors import LogError
    from benchrig.report import report_for_run

    try:
        report = report_for_run(result.log_path, result.run_dir)
    except LogError as err:
        console.print(f"[bold red]no report[/]: {err}")
        return result.exit_code or 1
    print_summary(report)
    return result.exit_code or report.exit_code


def _summary(result: RunResult) -> None:
    colour = {"completed": "green", "aborted": "red", "interrupted": "yellow"}[result.outcome]
    console.print(
        f"[bold {colour}]{result.outcome}[/]: {result.reason} ({result.steps_done} steps done)"
    )
    console.print(f"log: {result.log_path}")

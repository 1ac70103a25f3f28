"""What `benchrig run` prints around a run: the rig line, the plan, progress, the summary."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.markup import escape

from benchrig.cli.output import (
    console,
    err_console,
    plural,
    print_json,
    print_table,
    say,
    warn,
)
from benchrig.cli.plan_view import steps_table
from benchrig.cli.progress import progress_for
from benchrig.cli.prompter import TerminalOperator, YesOperator
from benchrig.cli.report_worker import NO_REPORT, ReportWorker
from benchrig.errors import RigError

if TYPE_CHECKING:
    from benchrig.plan import Plan, PlanStep
    from benchrig.protocol import Loaded, Protocol, Rig
    from benchrig.report import ReportResult
    from benchrig.runner import RunResult
    from benchrig.viz import RerunSink

#: ``schema_version`` of ``benchrig run --json``.
RUN_SUMMARY_VERSION = 1


@dataclass(frozen=True)
class ViewRequest:
    """The Rerun options of `benchrig run`: none of them, the default, means no viewer."""

    spawn: bool = False
    save: Path | None = None
    connect: str | None = None


def execute(
    protocol: Path,
    rig: Path | None,
    out_dir: Path,
    *,
    yes: bool,
    sim_faults: list[str],
    dry_run: bool,
    operator: str | None,
    view: ViewRequest | None = None,
    rehearse: bool = False,
    as_json: bool = False,
) -> int:
    """Load, plan, (run), report; returns the exit code. With ``as_json`` stdout holds only
    the final summary as JSON, and what people read goes to stderr."""
    from benchrig.plan import sensitivity_warnings
    from benchrig.protocol import load_protocol, load_rig
    from benchrig.protocol.planner import make_plan

    out = err_console if as_json else console
    loaded_rig = load_rig(rig)
    spec = loaded_rig.model
    loaded = load_protocol(protocol)
    plan = make_plan(loaded, loaded_rig)
    if spec.simulated:
        say(
            f"benchrig run: SIMULATED rig {spec.rig!r} ({loaded_rig.path}): twins, no hardware",
            to=out,
        )
    else:
        say(f"benchrig run: HARDWARE rig {spec.rig!r} ({loaded_rig.path})", to=out)
    if sim_faults:
        if not spec.simulated:
            raise RigError("--sim-fault is for the simulated rig; this rig is hardware")
        from benchrig.sim import parse_faults

        parse_faults(sim_faults)  # refuse a bad spec before anything starts
    if rehearse and not spec.simulated:
        raise RigError(
            "--rehearse is for a simulated rig (a person at the twin); on this hardware rig "
            "the prompts already come to you"
        )
    if rehearse:
        say("REHEARSAL: you answer every prompt and type the readings; the twins act", to=out)
    say(
        f"plan: {plural(len(plan.configurations), 'configuration')}, "
        f"{plural(len(plan.steps), 'step')}, about {plan.duration_s:.0f} s of steps",
        to=out,
    )
    for warning in sensitivity_warnings(plan):
        warn(warning)
    if dry_run:
        print_table(steps_table(plan), to=out)
        if as_json:
            print_json(_planned_summary(plan, loaded))
        return 0
    return _run(
        plan,
        loaded,
        loaded_rig,
        out_dir,
        yes=yes,
        sim_faults=sim_faults,
        operator=operator,
        view=view or ViewRequest(),
        rehearse=rehearse,
        as_json=as_json,
    )


def _run(
    plan: Plan,
    loaded: Loaded[Protocol],
    loaded_rig: Loaded[Rig],
    out_dir: Path,
    *,
    yes: bool,
    sim_faults: list[str],
    operator: str | None,
    view: ViewRequest,
    rehearse: bool = False,
    as_json: bool,
) -> int:
    from benchrig.runner import RunOptions, run_plan

    out = err_console if as_json else console
    sinks: list[RerunSink] = []
    if view != ViewRequest():  # Rerun is imported only for a view (it takes a second to load)
        from benchrig.viz import RerunSink, ViewerTarget

        target = ViewerTarget.from_cli(view=view.spawn, save=view.save, connect=view.connect)
        sinks = [RerunSink(target, plan=plan)] if target is not None else []
    progress = progress_for(plan, out, err_console)

    def on_step(step: PlanStep) -> None:
        progress.step(step)

    workers: list[ReportWorker] = []

    def on_started(run_dir: Path, simulated: bool) -> None:
        say(f"recording to {run_dir}/", to=out)
        progress.started()
        worker = None if as_json else ReportWorker.start()
        workers.extend([worker] if worker is not None else [])

    person = TerminalOperator(out, progress)
    ask = YesOperator(out, person) if yes else person
    options = RunOptions(
        out_dir=out_dir,
        operator=operator,
        sim_faults=sim_faults,
        on_step=on_step,
        on_started=on_started,
        extra_sinks=sinks,
        rehearse=rehearse,
    )
    try:
        with progress:
            result = run_plan(plan, loaded, loaded_rig, ask, options)
            elapsed_s = progress.clock.elapsed_s
    except BaseException:
        for worker in workers:
            worker.stop()
        raise
    finally:
        for sink in sinks:
            _close_view(sink)
    _summary(result, elapsed_s, plan, out)
    if view.save is not None:
        say(f"Rerun recording: {view.save}", to=out)
    reported = workers[0].report(result.log_path, result.run_dir) if workers else None
    if reported is not None:  # the worker printed the verdicts and the report line
        return result.exit_code or (1 if reported == NO_REPORT else reported)
    report, code = _report(result, out)
    if as_json:
        print_json(_run_summary(plan, loaded_rig, result, report, code, elapsed_s))
    return code


def _close_view(sink: RerunSink) -> None:
    """Close the live view; a viewer that failed does not change how the run ended."""
    from benchrig.errors import InputError

    try:
        sink.close()
    except InputError as err:
        warn(f"the live view failed: {err}")


def _report(result: RunResult, out: Console) -> tuple[ReportResult | None, int]:
    """The report from the log just closed, and the exit code (the run's own wins when it is
    not 0)."""
    from benchrig.cli.report_cmd import print_files, print_verdicts
    from benchrig.errors import LogError
    from benchrig.report import report_for_run

    try:
        report = report_for_run(
            result.log_path,
            result.run_dir,
            on_judged=lambda judged: print_verdicts(judged, out=out, run_notes=False),
        )
    except LogError as err:
        err_console.print(f"[bold red]no report:[/] {err}", soft_wrap=True)
        return None, result.exit_code or 1
    print_files(report, out=out)
    return report, result.exit_code or report.exit_code


def _summary(result: RunResult, elapsed_s: float, plan: Plan, out: Console) -> None:
    colour = {"completed": "green", "aborted": "red", "interrupted": "yellow"}[result.outcome]
    say(
        f"[bold {colour}]{result.outcome}[/]: {escape(result.reason)} "
        f"({result.steps_done} of {plural(len(plan.steps), 'step')} done, {elapsed_s:.0f} s; "
        f"planned about {plan.duration_s:.0f} s)",
        to=out,
    )
    say(f"log: {result.log_path}", to=out)


def _planned_summary(plan: Plan, loaded: Loaded[Protocol]) -> dict[str, Any]:
    """``run --dry-run --json``: what would run."""
    return {
        "schema_version": RUN_SUMMARY_VERSION,
        "protocol": str(loaded.path),
        "rig": plan.rig,
        "simulated": plan.simulated,
        "outcome": "planned",
        "steps_planned": len(plan.steps),
        "estimated_duration_s": round(float(plan.duration_s), 3),
    }


def _run_summary(
    plan: Plan,
    loaded_rig: Loaded[Rig],
    result: RunResult,
    report: ReportResult | None,
    exit_code: int,
    elapsed_s: float,
) -> dict[str, Any]:
    """``run --json``: how the run ended, where its evidence is, and its report."""
    from benchrig.cli.report_cmd import report_json

    return {
        "schema_version": RUN_SUMMARY_VERSION,
        "protocol": plan.protocol,
        "rig": plan.rig,
        "simulated": result.simulated,
        "outcome": result.outcome,
        "reason": result.reason,
        "exit_code": exit_code,
        "run_exit_code": result.exit_code,
        "steps_done": result.steps_done,
        "steps_planned": len(plan.steps),
        "estimated_duration_s": round(float(plan.duration_s), 3),
        "duration_s": round(elapsed_s, 3),
        "safe_state_verified": result.safe_state_verified,
        "run_dir": str(result.run_dir),
        "log": str(result.log_path),
        "report": None if report is None else report_json(report),
    }

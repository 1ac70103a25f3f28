"""`benchrig validate` and `benchrig run`: load, plan, and execute protocols on a rig."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape

from benchrig.cli.output import console

RIG_HELP = "Rig file; default: the built-in simulated rig."


def register(app: typer.Typer) -> None:
    """Add `validate` and `run` to the root app."""
    app.command("validate")(validate_cmd)
    app.command("run")(run_cmd)


def validate_cmd(
    protocol: Path = typer.Argument(..., help="Protocol YAML file."),
    rig: Path | None = typer.Option(None, "--rig", "-r", help=RIG_HELP),
    full: bool = typer.Option(False, "--full", help="List every step, repeats included."),
    json_out: bool = typer.Option(False, "--json", help="Print the plan as JSON."),
) -> None:
    """Load and plan a protocol on a rig, print the plan; nothing moves."""
    from benchrig.cli.output import print_json
    from benchrig.cli.plan_view import configurations_table, plan_json, steps_table
    from benchrig.plan import sensitivity_warnings
    from benchrig.protocol import load_protocol, load_rig
    from benchrig.protocol.planner import make_plan

    loaded_rig = load_rig(rig)
    loaded = load_protocol(protocol)
    plan = make_plan(loaded, loaded_rig)
    if json_out:
        print_json(plan_json(plan))
        return
    kind = "simulated rig" if plan.simulated else "hardware rig"
    console.print(f"{protocol}: valid on {kind} {plan.rig!r} ({loaded_rig.path})")
    console.print(configurations_table(plan))
    console.print(steps_table(plan, compact=not full))
    for warning in sensitivity_warnings(plan):
        console.print(f"[yellow]warning:[/] {escape(warning)}")


def run_cmd(
    protocol: Path = typer.Argument(..., help="Protocol YAML file."),
    rig: Path | None = typer.Option(None, "--rig", "-r", help=RIG_HELP),
    out: Path = typer.Option(
        Path("runs"), "--out", "-o", help="Folder for run directories.", metavar="DIR"
    ),
    yes: bool = typer.Option(
        False, "--yes", "-y", help="Answer confirmations with yes (never a scale reading)."
    ),
    sim_fault: list[str] = typer.Option(
        None,
        "--sim-fault",
        help="Inject a twin fault, e.g. weak_motor=0.7 (repeatable).",
        metavar="K=V",
    ),
    dry_run: bool = typer.Option(False, "--dry-run", help="Plan and print; nothing moves."),
    operator: str | None = typer.Option(
        None, "--operator", help="Operator name for the log.", metavar="NAME"
    ),
    rehearse: bool = typer.Option(
        False,
        "--rehearse",
        help="On a simulated rig: you answer every prompt and read the twin's scale display.",
    ),
    view: bool = typer.Option(False, "--view", help="Show the run live in the Rerun viewer."),
    rerun_save: Path | None = typer.Option(
        None, "--rerun-save", help="Write the live Rerun recording to FILE.rrd.", metavar="FILE"
    ),
    rerun_connect: str | None = typer.Option(
        None, "--rerun-connect", help="Stream to a running Rerun viewer at URL.", metavar="URL"
    ),
    as_json: bool = typer.Option(
        False,
        "--json",
        help="Print the final summary (outcome, files, report) as JSON on stdout; the rest "
        "goes to stderr.",
    ),
) -> None:
    """Run a protocol on a rig (default: the built-in simulated rig), record it, report it."""
    from benchrig.cli.run_session import ViewRequest, execute

    code = execute(
        protocol,
        rig,
        out,
        yes=yes,
        sim_faults=list(sim_fault or []),
        dry_run=dry_run,
        operator=operator,
        view=ViewRequest(view, rerun_save, rerun_connect),
        rehearse=rehearse,
        as_json=as_json,
    )
    raise typer.Exit(code)

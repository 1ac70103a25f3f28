"""`benchrig validate` and `benchrig run`: load, plan, and execute protocols on a rig."""

from __future__ import annotations

from pathlib import Path

import typer

from benchrig.cli.output import console

RIG_HELP = "Rig file; default: the built-in simulated rig."


def register(app: typer.Typer) -> None:
    """Add `validate` and `run` to the root app."""
    app.command("validate")(validate_cmd)


def validate_cmd(
    protocol: Path = typer.Argument(..., help="Protocol YAML file."),
    rig: Path | None = typer.Option(None, "--rig", "-r", help=RIG_HELP),
    full: bool = typer.Option(False, "--full", help="List every step, repeats included."),
) -> None:
    """Load and plan a protocol on a rig, print the plan; nothing moves."""
    from benchrig.cli.plan_view import configurations_table, steps_table
    from benchrig.protocol import load_protocol, load_rig
    from benchrig.protocol.planner import make_plan

    loaded_rig = load_rig(rig)
    loaded = load_protocol(protocol)
    plan = make_plan(loaded, loaded_rig)
    kind = "simulated rig" if plan.simulated else "hardware rig"
    console.print(f"{protocol}: valid on {kind} {plan.rig!r} ({loaded_rig.path})")
    console.print(configurations_table(plan))
    console.print(steps_table(plan, compact=not full))

"""`benchrig sim view`: the model in the Rerun viewer (registered on the `sim` group)."""

from __future__ import annotations

from pathlib import Path

import typer

from benchrig.cli.output import console
from benchrig.errors import InputError

CONFIG_HELP = (
    "A preset to show (repeatable): baseline, retracted-AD, elongated-AD, ... elongated-N. "
    "Default: all nine side by side."
)


def register(sim_app: typer.Typer) -> None:
    """Add `sim view` to the `sim` group."""
    sim_app.command("view")(view_cmd)


def view_cmd(
    config: list[str] = typer.Option(None, "--config", "-c", help=CONFIG_HELP),
    save: Path | None = typer.Option(
        None, "--save", help="Write the recording to FILE.rrd instead of opening a viewer."
    ),
    connect: str | None = typer.Option(
        None,
        "--connect",
        help="Stream to a running viewer, e.g. rerun+http://127.0.0.1:9876/proxy.",
    ),
    stride_mm: float = typer.Option(80.0, "--stride-mm", help="Length of the flat stance."),
    kappa_max: float = typer.Option(
        10.0, "--kappa-max", help="Keep the stance at condition number <= this (0: no ceiling)."
    ),
    resolution_mm: float = typer.Option(1.0, "--resolution-mm", min=0.05, help="Grid step."),
    poses: int = typer.Option(21, "--poses", min=2, help="Leg poses drawn along each stance."),
) -> None:
    """Workspace, max-|F_x| maps, the best stance and the leg walking it, per preset, in Rerun."""
    from benchrig.viz import ModelViewOptions, ViewerTarget, show_model

    if stride_mm <= 0:
        raise InputError(f"--stride-mm must be > 0, got {stride_mm:g}")
    target = ViewerTarget(save=save, connect=connect, spawn=save is None and connect is None)
    options = ModelViewOptions(
        stride_m=stride_mm / 1000.0,
        kappa_max=kappa_max if kappa_max > 0 else None,
        resolution_m=resolution_mm / 1000.0,
        poses=poses,
    )
    summaries = show_model(config or None, target, options)
    for summary in summaries:
        stance = (
            f"stance at y {summary.stance_y_m:.3f} m, mean max |F_x| "
            f"{summary.mean_fx_per_nm:.2f} N per N·m"
            if summary.stance_y_m is not None and summary.mean_fx_per_nm is not None
            else f"no stance ({summary.note})"
        )
        console.print(
            f"{summary.name}: usable area {summary.area_m2:.4f} m², {stance}", soft_wrap=True
        )
    console.print(f"model view sent to {target.describe()}", soft_wrap=True)

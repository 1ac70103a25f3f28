"""`benchrig sim view`: the model in the Rerun viewer (registered on the `sim` group)."""

from __future__ import annotations

from pathlib import Path

import typer

from benchrig.cli import options
from benchrig.cli.output import console
from benchrig.errors import InputError

CONFIG_HELP = f"{options.CONFIG_HELP} Repeatable; default: all nine side by side."


def register(sim_app: typer.Typer) -> None:
    """Add `sim view` to the `sim` group."""
    sim_app.command("view")(view_cmd)


def view_cmd(
    config: list[str] = typer.Option(None, "--config", "-c", help=CONFIG_HELP, metavar="NAME"),
    rerun_save: Path | None = options.rerun_save(
        "Write the recording to FILE.rrd instead of opening a viewer."
    ),
    rerun_connect: str | None = options.rerun_connect(
        "Stream to a running viewer at URL, e.g. rerun+http://127.0.0.1:9876/proxy."
    ),
    old_save: Path | None = options.hidden("--save"),
    old_connect: str | None = options.hidden("--connect"),
    stride_mm: float = typer.Option(
        80.0, "--stride-mm", help="Length of the flat stance, mm.", metavar="MM"
    ),
    kappa_max: float = typer.Option(
        10.0,
        "--kappa-max",
        help="Keep the stance at condition number <= this (0: no ceiling).",
        metavar="KAPPA",
    ),
    resolution_mm: float = typer.Option(
        1.0, "--resolution-mm", min=0.05, help="Grid step, mm.", metavar="MM"
    ),
    poses: int = typer.Option(
        21, "--poses", min=2, help="Leg poses drawn along each stance.", metavar="N"
    ),
) -> None:
    """Workspace, max-|F_x| maps, the best stance and the leg walking it, per preset, in Rerun."""
    from benchrig.viz import ModelViewOptions, ViewerTarget, show_model

    save = options.one_of(rerun_save, old_save, "--rerun-save", "--save")
    connect = options.one_of(rerun_connect, old_connect, "--rerun-connect", "--connect")
    if stride_mm <= 0:
        raise InputError(f"--stride-mm must be > 0, got {stride_mm:g}")
    target = ViewerTarget(save=save, connect=connect, spawn=save is None and connect is None)
    view_options = ModelViewOptions(
        stride_m=stride_mm / 1000.0,
        kappa_max=kappa_max if kappa_max > 0 else None,
        resolution_m=resolution_mm / 1000.0,
        poses=poses,
    )
    summaries = show_model(config or None, target, view_options)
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

"""`benchrig sim ...`: the five-bar model from the command line (workspace, point, stance)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from benchrig.cli import options
from benchrig.cli.output import console, print_json
from benchrig.errors import InputError

if TYPE_CHECKING:
    from benchrig.model import LinkLengths

sim_app = typer.Typer(help="Explore the five-bar leg model (no hardware).", no_args_is_help=True)

CONFIG_HELP = options.CONFIG_HELP
LENGTHS_HELP = "Override single lengths, e.g. 'A=0.12,N=5 cm' (metres unless a unit is given)."
#: Digits of lengths printed in metres (0.1 µm) and of angles in radians.
M_DIGITS = 4


def register(app: typer.Typer) -> None:
    """Add the `sim` group to the root app."""
    from benchrig.cli import sim_view, sweep_cmd

    sim_view.register(sim_app)
    sweep_cmd.register(sim_app)
    app.add_typer(sim_app, name="sim")


def _lengths(config: str, lengths: str | None) -> LinkLengths:
    from benchrig.model import resolve_lengths
    from benchrig.units import parse_assignments

    overrides = parse_assignments(lengths, "length") if lengths else None
    return resolve_lengths(config, overrides)


def _lengths_dict(lengths: LinkLengths) -> dict[str, float]:
    return {k: round(v, 9) for k, v in lengths.as_dict().items()}


@sim_app.command("workspace")
def workspace_cmd(
    config: list[str] = typer.Option(
        None, "--config", "-c", help=CONFIG_HELP + " Repeatable; default: all.", metavar="NAME"
    ),
    resolution_mm: float = typer.Option(
        1.0, "--resolution-mm", min=0.05, help="Grid step, mm.", metavar="MM"
    ),
    json_out: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
    plot_dir: Path | None = typer.Option(
        None, "--plot-dir", help="Write one PNG per preset.", metavar="DIR"
    ),
) -> None:
    """Usable workspace area of the presets beside the paper's table, with max-|F_x| maps."""
    import numpy as np

    from benchrig.model import PAPER_WORKSPACE_AREAS_M2, PRESET_ORDER, preset, workspace

    names = list(config) if config else list(PRESET_ORDER)
    geometries = [(name, preset(name)) for name in names]  # validate all before computing
    resolution_m = resolution_mm / 1000.0
    rows: list[dict[str, Any]] = []
    for name, lengths in geometries:
        grid = workspace(lengths, resolution_m)
        fx = grid.max_fx_per_nm[grid.usable]
        fx = fx[np.isfinite(fx)]  # exactly singular grid points have no finite force
        rows.append(
            {
                "name": name,
                "lengths_m": _lengths_dict(lengths),
                "area_m2": round(grid.area_m2, 6),
                "paper_area_m2": PAPER_WORKSPACE_AREAS_M2.get(name),
                "median_max_fx_per_nm": round(float(np.median(fx)), 3) if fx.size else None,
            }
        )
        if plot_dir is not None:
            from benchrig.plots import save_workspace_plot

            save_workspace_plot(grid, name, plot_dir / f"workspace-{name}.png")
    if json_out:
        print_json({"resolution_m": resolution_m, "configurations": rows})
        return
    from rich.table import Table

    table = Table(title=f"Usable workspace at {resolution_mm:g} mm (mode -+, elbows above foot)")
    for column in (
        "configuration",
        "A B C D E N (cm)",
        "area (m²)",
        "paper (m²)",
        "Δ (m²)",
        "median max|F_x| (N/N·m)",
    ):
        table.add_column(column, justify="right" if column != "configuration" else "left")
    for row in rows:
        cm = " ".join(f"{v * 100:g}" for v in row["lengths_m"].values())
        paper = row["paper_area_m2"]
        delta = f"{row['area_m2'] - paper:+.4f}" if paper is not None else "-"
        table.add_row(
            row["name"],
            cm,
            f"{row['area_m2']:.4f}",
            f"{paper:.4f}" if paper is not None else "-",
            delta,
            f"{row['median_max_fx_per_nm']}",
        )
    console.print(table)
    if plot_dir is not None:
        console.print(f"plots written to {plot_dir}/")


def _foot_coordinate(text: str, name: str) -> float:
    """``--x 3cm`` / ``--x 0.03`` -> metres (the units of ``--lengths``)."""
    from benchrig.units import UnitError, parse_quantity

    try:
        return parse_quantity(text, "length")
    except UnitError as err:
        raise InputError(f"--{name}: {err}") from None


def _point_lines(result: dict[str, Any], where: str) -> list[str]:
    """``sim point`` for people: angles, elbows, Jacobian, condition number, forces."""
    q = result["q_rad"]
    b, c = result["elbows_m"]["B"], result["elbows_m"]["C"]
    forces, signs = result["max_force_per_nm"], result["torque_signs"]
    kappa = result["condition_number"]
    rows = result["jacobian"]
    return [
        f"{where}: reachable, "
        + ("usable" if result["usable"] else "NOT usable (an elbow is below the foot)"),
        "q (rad): " + ", ".join(f"{k} {v:+.{M_DIGITS}f}" for k, v in q.items()),
        f"elbows (m): B_o ({b[0]:.{M_DIGITS}f}, {b[1]:.{M_DIGITS}f}), "
        f"C_o ({c[0]:.{M_DIGITS}f}, {c[1]:.{M_DIGITS}f})",
        "Jacobian d(x, y)/d(q_A, q_D) (m/rad): "
        + "; ".join("[" + ", ".join(f"{v:+.{M_DIGITS}f}" for v in row) + "]" for row in rows),
        "condition number " + ("inf (singular)" if kappa is None else f"{kappa:.3f}"),
        f"max |F_x| {forces['x']:.2f} N per N·m with torque signs {signs['x']}; "
        f"max |F_y| {forces['y']:.2f} N per N·m with {signs['y']}",
    ]


@sim_app.command("point")
def point_cmd(
    x: str = typer.Option(
        ..., "--x", help="Foot x: metres, or with a unit (3cm, 30 mm).", metavar="X"
    ),
    y: str = typer.Option(
        ...,
        "--y",
        help="Foot y: metres, or with a unit (below the motors: y < 0, e.g. -14cm).",
        metavar="Y",
    ),
    config: str = typer.Option("baseline", "--config", "-c", help=CONFIG_HELP, metavar="NAME"),
    lengths: str | None = typer.Option(None, "--lengths", help=LENGTHS_HELP, metavar="L=V,..."),
    mode: str = typer.Option("-+", "--mode", help="Working mode: signs of the q_A, q_D branches."),
    json_out: bool = typer.Option(False, "--json", help="Print JSON instead of text."),
) -> None:
    """Kinematics and statics of the leg with its foot at (x, y)."""
    from benchrig.model import (
        condition_number,
        inverse_kinematics,
        jacobian,
        max_force_per_nm,
    )

    x_m, y_m = _foot_coordinate(x, "x"), _foot_coordinate(y, "y")
    geometry = _lengths(config, lengths)
    state = inverse_kinematics(geometry, x_m, y_m, mode)
    jac = jacobian(geometry, state)
    forces = max_force_per_nm(jac)
    kappa = float(condition_number(jac))
    result: dict[str, Any] = {
        "reachable": bool(state.reachable),
        "usable": bool(state.usable),
        "q_rad": {k: float(getattr(state, f"q_{k.lower()}")) for k in "ABCD"},
        "elbows_m": {
            "B": [float(v) for v in state.elbow_b],
            "C": [float(v) for v in state.elbow_c],
        },
        "jacobian": [[float(v) for v in row] for row in jac],
        "condition_number": kappa if kappa < 1e300 else None,
        "max_force_per_nm": {"x": float(forces.fx_per_nm), "y": float(forces.fy_per_nm)},
        "torque_signs": {
            "x": [int(s) for s in forces.signs_x],
            "y": [int(s) for s in forces.signs_y],
        },
    }
    if json_out:
        print_json(result)
        return
    for line in _point_lines(result, f"foot ({x_m:g}, {y_m:g}) m, {config}, mode {mode}"):
        console.print(line, markup=False)


@sim_app.command("forces")
def forces_cmd(
    plot: Path = typer.Option(..., "--plot", help="PNG file to write.", metavar="FILE"),
    config: str = typer.Option("baseline", "--config", "-c", help=CONFIG_HELP, metavar="NAME"),
    lengths: str | None = typer.Option(None, "--lengths", help=LENGTHS_HELP, metavar="L=V,..."),
    resolution_mm: float = typer.Option(
        1.0, "--resolution-mm", min=0.05, help="Grid step, mm.", metavar="MM"
    ),
    stride_mm: float = typer.Option(
        80.0, "--stride-mm", help="Draw the leg at this stance start.", metavar="MM"
    ),
    kappa_max: float = typer.Option(
        10.0, "--kappa-max", help="Condition ceiling of the stance.", metavar="KAPPA"
    ),
    json_out: bool = typer.Option(
        False, "--json", help="Print what the maps show (ranges, colour caps, the pose) as JSON."
    ),
) -> None:
    """Heat maps of max |F_x|, max |F_y| and condition number, the leg at its best stance start."""
    from benchrig.model import best_stance, workspace
    from benchrig.plots import save_force_maps

    geometry = _lengths(config, lengths)
    grid = workspace(geometry, resolution_mm / 1000.0)
    stance = best_stance(geometry, stride_mm / 1000.0, kappa_max=kappa_max, grid=grid)
    scales = save_force_maps(grid, config, stance.start, plot)
    summary = _forces_summary(config, geometry, grid, stance, scales, plot)
    if json_out:
        print_json(summary)
        return
    console.print(f"wrote {plot}")
    for name, scale in summary["maps"].items():
        capped = (
            f"; colours capped at {scale['colour_max']:.3g} (97th percentile), "
            f"{scale['above_cap_fraction'] * 100:.1f} % of the workspace above"
            if scale["capped"]
            else ""
        )
        console.print(
            f"  {name}: {scale['min']:.3g} to {scale['max']:.3g} over the usable workspace"
            f"{capped}; at the stance start {scale['at_pose']:.3g}",
            markup=False,
        )


def _forces_summary(
    config: str, geometry: LinkLengths, grid: Any, stance: Any, scales: Any, plot: Path
) -> dict[str, Any]:
    """``sim forces --json``: each map's range over the usable workspace, where its colours are
    capped, and its value at the stance start drawn."""
    import numpy as np

    from benchrig.model import condition_number, jacobian, max_force_per_nm

    jac = jacobian(geometry, stance.start)
    force = max_force_per_nm(jac)
    at_pose = {
        "max_fx_per_nm": float(force.fx_per_nm),
        "max_fy_per_nm": float(force.fy_per_nm),
        "condition_number": float(condition_number(jac)),
    }
    maps: dict[str, Any] = {}
    for name, values in (
        ("max_fx_per_nm", grid.max_fx_per_nm),
        ("max_fy_per_nm", grid.max_fy_per_nm),
        ("condition_number", grid.condition),
    ):
        usable = values[grid.usable & np.isfinite(values)]
        scale = scales[name]
        maps[name] = {
            "min": float(usable.min()) if usable.size else None,
            "max": float(usable.max()) if usable.size else None,
            "colour_min": scale.vmin,
            "colour_max": scale.vmax,
            "capped": scale.capped,
            "above_cap_fraction": float(np.mean(usable > scale.vmax)) if usable.size else 0.0,
            "at_pose": at_pose[name],
        }
    return {
        "configuration": config,
        "lengths_m": _lengths_dict(geometry),
        "resolution_m": grid.resolution_m,
        "usable_area_m2": grid.area_m2,
        "plot": str(plot),
        "stance_start": {
            "foot_m": [stance.x_start_m, stance.y_m],
            "q_rad": {k: float(getattr(stance.start, f"q_{k.lower()}")) for k in "ABCD"},
        },
        "maps": maps,
    }


@sim_app.command("stance")
def stance_cmd(
    config: str = typer.Option("baseline", "--config", "-c", help=CONFIG_HELP, metavar="NAME"),
    lengths: str | None = typer.Option(None, "--lengths", help=LENGTHS_HELP, metavar="L=V,..."),
    stride_mm: float = typer.Option(
        80.0, "--stride-mm", help="Length of the flat stance, mm.", metavar="MM"
    ),
    kappa_max: float | None = typer.Option(
        10.0, "--kappa-max", help="Keep the stance at condition number <= this (0: no ceiling)."
    ),
    resolution_mm: float = typer.Option(1.0, "--resolution-mm", min=0.05),
    clearance_mm: float = typer.Option(
        0.0, "--clearance-mm", min=0.0, help="Swing height that must fit above the stance."
    ),
    direction: str = typer.Option(
        "+x",
        "--direction",
        help="The end where the stance starts: +x (the foot sweeps towards -x) or -x.",
    ),
    json_out: bool = typer.Option(False, "--json", help="Print JSON instead of text."),
) -> None:
    """The flat stance of a given stride with the greatest mean max-|F_x|, its start pose, both
    ends' forces and the start's sensitivity to a foot error (resolution-converged with a
    condition-number ceiling)."""
    from benchrig.model import best_stance, jacobian, max_force_per_nm
    from benchrig.plan import STANCE_ENDS, stance_sweep

    if stride_mm <= 0:
        raise InputError(f"--stride-mm must be > 0, got {stride_mm:g}")
    if direction not in STANCE_ENDS:
        raise InputError(
            f"--direction must be -x or +x (the end where the stance starts), got {direction!r}"
        )
    geometry = _lengths(config, lengths)
    ceiling = kappa_max if kappa_max else None
    stance = best_stance(
        geometry,
        stride_mm / 1000.0,
        resolution_mm / 1000.0,
        direction=stance_sweep(direction),
        kappa_max=ceiling,
        clearance_m=clearance_mm / 1000.0,
    )
    start_force = max_force_per_nm(jacobian(geometry, stance.start))
    result: dict[str, Any] = {
        "configuration": config,
        "lengths_m": _lengths_dict(geometry),
        "stride_m": stance.stride_m,
        "direction": direction,
        "clearance_m": clearance_mm / 1000.0,
        "resolution_m": resolution_mm / 1000.0,
        "refined": stance.refined,
        "y_m": stance.y_m,
        "x_start_m": stance.x_start_m,
        "x_end_m": stance.x_end_m,
        "kappa_max": ceiling,
        "mean_max_fx_per_nm": stance.mean_fx_per_nm,
        "min_max_fx_per_nm": stance.min_fx_per_nm,
        "max_condition_number": stance.max_condition,
        "start_max_fx_per_nm": stance.start_fx_per_nm,
        "other_end_max_fx_per_nm": stance.end_fx_per_nm,
        "start_sensitivity_per_mm": stance.start_sensitivity_per_mm,
        "other_end_sensitivity_per_mm": stance.end_sensitivity_per_mm,
        "start_pose": {
            "foot_m": [stance.x_start_m, stance.y_m],
            "q_rad": {k: float(getattr(stance.start, f"q_{k.lower()}")) for k in "ABCD"},
            "max_fx_per_nm": float(start_force.fx_per_nm),
            "torque_signs_x": [int(s) for s in start_force.signs_x],
        },
    }
    if json_out:
        print_json(result)
        return
    console.print(
        f"{config}: best {stance.stride_m * 1000:g} mm stance at y = {stance.y_m:.4f} m from x = "
        f"{stance.x_start_m:.4f} to {stance.x_end_m:.4f} m; mean max|F_x| "
        f"{stance.mean_fx_per_nm:.2f} N per N·m (min {stance.min_fx_per_nm:.2f}, κ <= "
        f"{stance.max_condition:.2f}){'' if stance.refined else ' [grid result, not refined]'}"
    )
    q = result["start_pose"]["q_rad"]
    console.print(
        "start pose q (rad): "
        + ", ".join(f"{k} {v:+.4f}" for k, v in q.items())
        + f"; max|F_x| there {stance.start_fx_per_nm:.2f} N per N·m "
        f"({stance.start_sensitivity_per_mm * 100:.1f} % per mm of foot error), at the other "
        f"end {stance.end_fx_per_nm:.2f} ({stance.end_sensitivity_per_mm * 100:.1f} % per mm)"
    )

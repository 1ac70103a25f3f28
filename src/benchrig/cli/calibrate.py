"""`benchrig calibrate LOG...`: fit the bench's torque constant, friction and offsets from its
own runs, with 95 % intervals, holdout E_n, the calibrated rig file and plots.

Thin: the work is in ``benchrig.calibrate`` (imported inside the command so ``benchrig --help``
stays fast). Exit 0 on a fit; 2 on bad input or when the logs cannot separate the parameters.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.markup import escape
from rich.table import Table

from benchrig.cli.output import console, err_console, print_json, say

if TYPE_CHECKING:
    from benchrig.calibrate import Calibration


def register(app: typer.Typer) -> None:
    """Add `calibrate` to the root app."""
    app.command("calibrate")(calibrate_cmd)


def _fmt(value: float, unit: str) -> str:
    if unit == "rad":
        return f"{value:.5f} rad ({math.degrees(value):.3f}°)"
    return f"{value:.5g} {unit}"


def _en(value: float | None) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:+.2f}"


def _table(result: Calibration) -> Table:
    table = Table(title="calibration", title_justify="left")
    for name in ("parameter", "fitted", "95 % interval", "rig"):
        table.add_column(name, justify="left" if name == "parameter" else "right")
    found = result.fit
    for p, value, (lo, hi) in zip(found.free, found.theta, found.ci95, strict=True):
        interval = f"[{lo:.5g}, {hi:.5g}] {p.unit}"
        if p.unit == "rad":
            interval = f"[{math.degrees(lo):.3f}, {math.degrees(hi):.3f}]°"
        table.add_row(
            escape(p.name),
            _fmt(float(value), p.unit),
            interval,
            _fmt(result.rig.values.get(p), p.unit),
        )
    return table


def _print(result: Calibration) -> None:
    found = result.fit
    say(
        f"{len(result.samples)} samples from {len(result.samples.logs)} log(s), "
        f"{len(found.free)} parameter(s), loss {found.loss}"
    )
    console.print(_table(result))
    say(
        f"residual RMS {found.residual_rms_n:.3f} N; condition number "
        f"{found.identifiability.condition:.3g}"
    )
    names = [p.name for p in found.free]
    for i, a in enumerate(names):
        for j in range(i + 1, len(names)):
            say(f"correlation {escape(a)} / {escape(names[j])}: {found.correlation[i, j]:+.2f}")
    for h in result.holdouts:
        say(
            f"holdout {escape(h.configuration)}: measured {h.measured_n:.2f} N, predicted "
            f"{h.predicted_n:.2f} ± {2 * h.u_predicted_n:.2f} N, E_n {h.en:+.2f} (with the rig's "
            f"values: {h.predicted_rig_n:.2f} N, E_n {h.en_rig:+.2f})"
        )


def calibrate_cmd(
    logs: list[Path] = typer.Argument(
        ...,
        help="Run logs (.mcap), e.g. of protocols/calibrate.yaml.",
        show_default=False,
        metavar="LOG...",
    ),
    fit: list[str] = typer.Option(
        [],
        "--fit",
        help="Fit torque_constant, friction or offset (repeat; default: "
        "torque_constant and friction).",
        metavar="QUANTITY",
    ),
    per_motor: bool = typer.Option(
        False, "--per-motor", help="A torque constant and a friction per motor, not common."
    ),
    holdout: list[str] = typer.Option(
        [],
        "--holdout",
        help="Fit without this configuration, then predict it and give its E_n (repeat).",
        metavar="CONFIGURATION",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON."),
    write_rig: Path | None = typer.Option(
        None, "--write-rig", help="Write the rig file with the fitted values.", metavar="OUT.yaml"
    ),
    rig: Path | None = typer.Option(
        None, "--rig", "-r", help="The rig to start from and rewrite; default: the first log's."
    ),
    loss: str = typer.Option(
        "linear",
        "--loss",
        help="linear (least squares), or robust: soft_l1, huber, cauchy, arctan.",
    ),
    plot_dir: Path | None = typer.Option(
        None, "--plot-dir", help="Write the figures (PNG) here.", metavar="DIR"
    ),
    judge: list[Path] = typer.Option(
        [],
        "--judge",
        help="Judge this run log (e.g. a pull_force run) with its own rig and "
        "with the calibrated one (repeat).",
        metavar="LOG",
    ),
) -> None:
    """Calibrate the bench from its own runs: fit, intervals, identifiability, holdout."""
    from benchrig.calibrate import (
        FitRequest,
        calibrate,
        judge_logs,
        judged_json,
        to_json,
        write_plots,
        write_rig_file,
    )
    from benchrig.calibrate.fit import LOSSES
    from benchrig.calibrate.parameters import QUANTITIES
    from benchrig.errors import InputError

    unknown = [q for q in fit if q not in QUANTITIES]
    if unknown:
        raise InputError(f"--fit {unknown[0]!r}: the quantities are {', '.join(QUANTITIES)}")
    if loss not in LOSSES:
        raise InputError(f"--loss {loss!r}: the losses are {', '.join(LOSSES)}")
    quantities = tuple(q for q in QUANTITIES if q in fit) or ("torque_constant", "friction")
    request = FitRequest(quantities, per_motor)
    result = calibrate(logs, request, holdout, rig, loss)  # type: ignore[arg-type]
    if write_rig is not None:
        write_rig_file(write_rig, result)
    figures = write_plots(plot_dir, result.samples, result.fit) if plot_dir else []
    judged = judge_logs(result, judge)
    if as_json:
        payload = to_json(result)
        payload["judged"] = judged_json(judged)
        if write_rig is not None:
            payload["rig_written"] = str(write_rig)
        payload["figures"] = [str(p) for p in figures]
        print_json(payload)
        return
    _print(result)
    for j in judged:
        say(
            f"judged {escape(j.log)} {escape(j.configuration)}: with its rig {j.verdict_rig} "
            f"(E_n {_en(j.en_rig)}), with the calibrated rig {j.verdict_calibrated} "
            f"(E_n {_en(j.en_calibrated)})"
        )
    if write_rig is not None:
        say(f"calibrated rig: {escape(str(write_rig))}")
    for path in figures:
        err_console.print(f"figure: {escape(str(path))}")

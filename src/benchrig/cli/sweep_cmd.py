"""`benchrig sim sweep` and `benchrig sim pairs`: design sweeps on dask.distributed, and the
morphing pairs read from their results (registered on the `sim` group)."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import typer

from benchrig.cli.output import console, err_console, print_json
from benchrig.errors import InputError

VARY_HELP = "A varied link, LINK=START:STOP:STEP (inclusive), e.g. A=5cm:15cm:1cm. Repeatable."


def register(sim_app: typer.Typer) -> None:
    """Add `sim sweep` and `sim pairs` to the `sim` group."""
    sim_app.command("sweep")(sweep_cmd)
    sim_app.command("pairs")(pairs_cmd)


def _progress() -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
    )
    from rich.text import Text

    class DesignsPerSecond(ProgressColumn):
        """Designs evaluated by this run per second since it started (not those resumed)."""

        def render(self, task: Any) -> Text:
            rate = task.fields.get("rate")
            return Text("-- designs/s" if not rate else f"{rate:.1f} designs/s")

    class Remaining(ProgressColumn):
        """Time left at this run's mean rate."""

        def render(self, task: Any) -> Text:
            rate = task.fields.get("rate")
            if not rate:
                return Text("remaining -:--:--")
            left = int((task.total - task.completed) / rate)
            return Text(f"remaining {left // 3600}:{left // 60 % 60:02d}:{left % 60:02d}")

    return Progress(
        TextColumn("sweep"),
        BarColumn(),
        MofNCompleteColumn(),
        DesignsPerSecond(),
        TimeElapsedColumn(),
        Remaining(),
        console=err_console,
    )


def sweep_cmd(
    vary: list[str] = typer.Option(..., "--vary", help=VARY_HELP),
    out: Path = typer.Option(..., "--out", help="Parquet dataset directory to write."),
    base: str = typer.Option("baseline", "--base", help="Preset giving the links not varied."),
    resolution_mm: float = typer.Option(2.0, "--resolution-mm", min=0.05, help="Grid step."),
    stride_mm: float = typer.Option(80.0, "--stride-mm", help="Stance length."),
    kappa_max: float = typer.Option(6.0, "--kappa-max", help="Condition ceiling of the stance."),
    clearance_mm: float = typer.Option(30.0, "--clearance-mm", min=0.0, help="Swing height."),
    direction: str = typer.Option(
        "+x", "--direction", help="The end where each stance starts: +x or -x."
    ),
    refine_stance: bool = typer.Option(
        False,
        "--refine-stance",
        help="Refine each stance in continuous coordinates (about 0.5 s more a design).",
    ),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Run on an existing dask.distributed scheduler, tcp://HOST:PORT."
    ),
    workers: int | None = typer.Option(
        None, "--workers", min=1, help="Local cluster size (default: one process per core)."
    ),
    batch_size: int = typer.Option(16, "--batch-size", min=1, help="Designs per task."),
    resume: bool = typer.Option(False, "--resume", help="Skip designs already in --out."),
    plot: Path | None = typer.Option(None, "--plot", help="Write the Pareto front to FILE.png."),
    json_out: bool = typer.Option(False, "--json", help="Print a JSON summary."),
) -> None:
    """Score every combination of the varied links (area, stance force, vertical force,
    conditioning) on Dask, one Parquet part per batch of designs."""
    from benchrig.design import DesignSpace, SweepSettings, parse_vary, plan_sweep, run_sweep
    from benchrig.design.cluster import open_client

    if scheduler is not None and workers is not None:
        raise InputError(
            "give --scheduler (an existing cluster) or --workers (a local one), not both"
        )
    from benchrig.plan import STANCE_ENDS, stance_sweep

    if direction not in STANCE_ENDS:
        raise InputError(
            f"--direction must be -x or +x (the end where the stance starts), got {direction!r}"
        )
    if not (stride_mm > 0 and kappa_max > 0):
        raise InputError("--stride-mm and --kappa-max must be > 0")
    space = DesignSpace.build(base, [parse_vary(v) for v in vary])
    settings = SweepSettings(
        resolution_m=resolution_mm / 1000.0,
        stride_m=stride_mm / 1000.0,
        kappa_max=kappa_max,
        clearance_m=clearance_mm / 1000.0,
        direction=stance_sweep(direction),
        refine_stance=refine_stance,
    )
    plan = plan_sweep(space, settings, out, resume)
    with open_client(scheduler, workers) as client, _progress() as progress:
        task = progress.add_task("designs", total=space.size, completed=plan.already_done)
        started, evaluated = time.perf_counter(), [0]

        def advance(designs: int) -> None:
            evaluated[0] += designs
            rate = evaluated[0] / max(time.perf_counter() - started, 1e-9)
            progress.update(task, advance=designs, rate=rate)

        outcome = run_sweep(client, plan, batch_size, on_batch=advance)
    summary = _summary(out, outcome, scheduler)
    if plot is not None:
        _plot(out, settings, plot)
        summary["plot"] = str(plot)
    if json_out:
        print_json(summary)
        return
    console.print(
        f"{summary['designs']} designs in {out}: {summary['evaluated']} evaluated now "
        f"({summary['skipped']} already there) in {summary['elapsed_s']:.1f} s, "
        f"{summary['designs_per_s']:.1f} designs/s on {summary['workers']} worker(s) "
        f"({summary['where']}); status: "
        + ", ".join(f"{k} {v}" for k, v in summary["status"].items()),
        soft_wrap=True,
    )
    for label, pick in summary["picks"].items():
        console.print(
            f"{label}: {pick['lengths_cm']} cm, area {pick['area_m2']:.4f} m², stance "
            f"{pick['stance_mean_fx_per_nm']:.2f} N per N·m",
            soft_wrap=True,
        )
    if plot is not None:
        console.print(f"Pareto front written to {plot}")


def _summary(out: Path, outcome: Any, scheduler: str | None) -> dict[str, Any]:
    from benchrig.design import LENGTH_COLUMNS, read_results
    from benchrig.design.pareto import picks

    frame = read_results(out)
    chosen = {}
    for label, row in picks(frame).items():
        chosen[label] = {
            "design_id": int(row["design_id"]),
            "lengths_cm": " ".join(f"{c[0]}={row[c] * 100:g}" for c in LENGTH_COLUMNS),
            "area_m2": float(row["area_m2"]),
            "stance_mean_fx_per_nm": float(row["stance_mean_fx_per_nm"]),
        }
    rate = outcome.designs_per_s
    return {
        "out": str(out),
        "designs": outcome.designs,
        "evaluated": outcome.evaluated,
        "skipped": outcome.skipped,
        "elapsed_s": round(outcome.elapsed_s, 3),
        "designs_per_s": round(rate, 3) if math.isfinite(rate) else None,
        "workers": outcome.workers,
        "where": scheduler or "local cluster",
        "status": {str(k): int(v) for k, v in frame["status"].value_counts().items()},
        "picks": chosen,
    }


def _plot(out: Path, settings: Any, path: Path) -> None:
    from benchrig.design import read_results
    from benchrig.design.pareto import preset_rows, save_pareto_plot

    save_pareto_plot(read_results(out), preset_rows(settings), path)


def pairs_cmd(
    results: Path = typer.Argument(..., help="A sweep's Parquet dataset (its --out)."),
    actuated: str = typer.Option("N,B,C", "--actuated", help="Links the leg can change."),
    top: int = typer.Option(10, "--top", min=1, help="Pairs to list."),
    json_out: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Morphing pairs (search: largest area, rescue: largest stance force) reachable by changing
    only the actuated links, best trade-off first, with the paper's own pair to compare."""
    from benchrig.design import SweepSettings, read_meta, read_results
    from benchrig.design.pairs import morphing_pairs, paper_pair, parse_actuated

    links = parse_actuated(actuated)
    frame = read_results(results)
    meta = read_meta(results)
    settings = SweepSettings(**meta["settings"]) if "settings" in meta else SweepSettings()
    rows = [paper_pair(settings), *morphing_pairs(frame, links, top)]
    if json_out:
        print_json({"results": str(results), "actuated": list(links), "pairs": rows})
        return
    from rich.table import Table

    table = Table(title=f"Morphing pairs changing only {', '.join(links)}")
    for column in (
        "source",
        "fixed",
        "search",
        "rescue",
        "area (m²) s / r",
        "F (N/N·m) s / r",
        "gains",
    ):
        table.add_column(column)
    for row in rows:
        table.add_row(
            row["source"],
            row["fixed"],
            row["search"],
            row["rescue"],
            f"{row['search_area_m2']:.4f} / {row['rescue_area_m2']:.4f}",
            f"{row['search_fx_per_nm']:.2f} / {row['rescue_fx_per_nm']:.2f}",
            f"area ×{row['area_gain']:.2f}, force ×{row['force_gain']:.2f}",
        )
    console.print(table)

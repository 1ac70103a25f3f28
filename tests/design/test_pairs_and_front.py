"""The Pareto front, the search/rescue picks and the morphing pairs, on data built by hand and on
a small sweep written without Dask; `sim pairs` lists the paper's pair beside the sweep's."""

import json

import numpy as np
import pandas as pd
import pytest

from benchrig.design import DesignSpace, SweepSettings, evaluate_batch, parse_vary, plan_sweep
from benchrig.design.pairs import morphing_pairs, paper_pair, parse_actuated
from benchrig.design.pareto import pareto_mask, picks, preset_rows, save_pareto_plot
from benchrig.design.store import read_results, write_part
from benchrig.errors import InputError
from benchrig.model import preset, workspace_area


def test_pareto_mask_keeps_exactly_the_undominated_designs():
    area = np.array([1.0, 2.0, 3.0, 2.0, 1.5, 3.0])
    force = np.array([5.0, 4.0, 1.0, 3.0, 4.5, 0.5])
    # (2, 3) is beaten by (2, 4); (3, 0.5) by (3, 1); the rest trade area for force.
    assert pareto_mask(area, force).tolist() == [True, True, True, False, True, False]


def _frame(rows):
    columns = [
        "design_id",
        "A_m",
        "B_m",
        "C_m",
        "D_m",
        "E_m",
        "N_m",
        "area_m2",
        "stance_mean_fx_per_nm",
        "status",
    ]
    return pd.DataFrame(rows, columns=columns)


def test_pairs_change_only_the_actuated_links_and_rank_by_both_gains():
    frame = _frame(
        [
            [0, 0.1, 0.2, 0.2, 0.1, 0.05, 0.00, 0.10, 10.0, "ok"],
            [1, 0.1, 0.2, 0.2, 0.1, 0.05, 0.20, 0.05, 20.0, "ok"],  # same A..E: pair with 0
            [2, 0.1, 0.2, 0.2, 0.1, 0.05, 0.10, 0.20, 5.0, "no stance fits"],  # not ok
            [3, 0.12, 0.2, 0.2, 0.1, 0.05, 0.00, 0.09, 12.0, "ok"],
            [4, 0.12, 0.2, 0.2, 0.1, 0.05, 0.20, 0.08, 12.5, "ok"],  # small gains
            [5, 0.14, 0.2, 0.2, 0.1, 0.05, 0.00, 0.09, 12.0, "ok"],  # alone: no pair
        ]
    )
    rows = morphing_pairs(frame, ("N",))
    assert [r["search"] for r in rows] == ["N=0 cm", "N=0 cm"]
    assert rows[0]["fixed"].startswith("A=10 ") and rows[0]["rescue"] == "N=20 cm"
    assert rows[0]["area_gain"] == pytest.approx(2.0) and rows[0]["force_gain"] == pytest.approx(
        2.0
    )
    assert rows[1]["fixed"].startswith("A=12 ")
    assert len(morphing_pairs(frame, ("N",), top=1)) == 1
    # Everything actuated: one group, the overall extremes.
    (whole,) = morphing_pairs(frame, ("A", "B", "C", "D", "E", "N"))
    assert whole["search_area_m2"] == 0.10 and whole["rescue_fx_per_nm"] == 20.0
    with pytest.raises(InputError, match="--actuated"):
        parse_actuated("N,X")


def test_the_papers_pair_is_scored_like_any_design():
    settings = SweepSettings(resolution_m=0.005)
    row = paper_pair(settings)
    assert row["source"] == "paper" and row["search"] == "N=0 B=30 C=30 cm"
    search = preset("baseline").with_overrides(B=0.3, C=0.3, N=0.0)
    assert row["search_area_m2"] == workspace_area(search, 0.005)
    assert row["area_gain"] > 1.0  # the search geometry has the larger workspace


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "r.parquet"
    settings = SweepSettings(resolution_m=0.005)
    space = DesignSpace.build(
        "baseline", [parse_vary("B=15cm:30cm:5cm"), parse_vary("N=0:20cm:10cm")]
    )
    plan = plan_sweep(space, settings, out)
    write_part(out, evaluate_batch(settings, plan.todo, plan.table[plan.todo]))
    return out, settings


def test_sim_pairs_lists_the_papers_pair_beside_the_sweeps(small_sweep, run_cli):
    out, _ = small_sweep
    result = run_cli("sim", "pairs", str(out), "--actuated", "N,B", "--json")
    assert result.exit_code == 0, result.stderr
    pairs = json.loads(result.stdout)["pairs"]
    assert pairs[0]["source"] == "paper"
    assert {p["source"] for p in pairs[1:]} == {"sweep"}
    assert all(p["search"] != p["rescue"] for p in pairs)
    table = run_cli("sim", "pairs", str(out))
    assert table.exit_code == 0 and "paper" in table.stdout
    missing = run_cli("sim", "pairs", str(out.parent / "nothing"))
    assert missing.exit_code == 2 and "no results" in missing.stderr


def test_plot_marks_the_front_presets_and_picks(small_sweep, tmp_path):
    out, settings = small_sweep
    frame = read_results(out)
    chosen = picks(frame)
    assert chosen["search"]["area_m2"] == frame[frame.status == "ok"]["area_m2"].max()
    assert (
        chosen["rescue"]["stance_mean_fx_per_nm"]
        == frame[frame.status == "ok"]["stance_mean_fx_per_nm"].max()
    )
    presets = preset_rows(settings)
    assert len(presets) == 9 and presets["name"].iloc[0] == "baseline"
    path = save_pareto_plot(frame, presets, tmp_path / "front.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000

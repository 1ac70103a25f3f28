"""`benchrig sim view`: the presets' spaces written headlessly and read back."""

from __future__ import annotations

import numpy as np
import pytest

from benchrig.model import best_stance, preset, workspace
from benchrig.viz import ModelViewOptions, ViewerTarget, paths, read_rrd, show_model

OPTIONS = ModelViewOptions(resolution_m=0.002, poses=11)


@pytest.fixture(scope="module")
def model_rrd(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "model.rrd"
    summaries = show_model(["baseline", "elongated-N"], ViewerTarget(save=path), OPTIONS)
    return summaries, read_rrd(path, timeline=paths.POSE_TIMELINE)


def test_each_preset_gets_its_own_space(model_rrd):
    summaries, contents = model_rrd
    assert [s.name for s in summaries] == ["baseline", "elongated-N"]
    for name in ("baseline", "elongated-N"):
        for item in (
            "leg/links",
            "leg/joints",
            "leg/foot",
            "force",
            "stance",
            "stance_fx",
            "workspace/max_fx",
            "workspace/outline",
        ):
            assert paths.model(name, item) in contents.entities
    assert not any(e.startswith("/model/retracted") for e in contents.entities)
    assert contents.blueprints == 1


def test_the_leg_walks_the_best_stance(model_rrd):
    _, contents = model_rrd
    lengths = preset("elongated-N")
    grid = workspace(lengths, OPTIONS.resolution_m)
    stance = best_stance(lengths, OPTIONS.stride_m, kappa_max=OPTIONS.kappa_max, grid=grid)
    feet = contents.rows(paths.model("elongated-N", "leg/foot"), "Points2D:positions")
    assert [t for t, _ in feet] == list(range(OPTIONS.poses))
    xs = np.linspace(stance.x_start_m, stance.x_end_m, OPTIONS.poses)
    for (_, value), x in zip(feet, xs, strict=True):
        np.testing.assert_allclose(value[0], [x, stance.y_m], atol=1e-6)
    strip = contents.static(paths.model("elongated-N", "stance"), "LineStrips2D:strips")[0][0]
    np.testing.assert_allclose(
        strip, [[stance.x_start_m, stance.y_m], [stance.x_end_m, stance.y_m]], atol=1e-7
    )


def test_the_heat_map_is_the_workspace_grid(model_rrd):
    _, contents = model_rrd
    grid = workspace(preset("baseline"), OPTIONS.resolution_m)
    fmt = contents.static(paths.model("baseline", "workspace/max_fx"), "Image:format")[0][0]
    assert (fmt["height"], fmt["width"]) == grid.usable.shape
    buffer = contents.static(paths.model("baseline", "workspace/max_fx"), "Image:buffer")[0][0]
    alpha = np.frombuffer(bytes(buffer), dtype=np.uint8).reshape(*grid.usable.shape, 4)[..., 3]
    np.testing.assert_array_equal(alpha > 0, grid.usable & np.isfinite(grid.max_fx_per_nm))


def test_the_summary_lists_areas_beside_the_paper(model_rrd):
    summaries, contents = model_rrd
    text = contents.static(f"{paths.MODEL}/summary", "TextDocument:text")[0][0]
    assert "| baseline | 10 20 20 10 5 10 | 0.0902 | 0.0902 |" in text
    assert summaries[1].stance_y_m is not None and summaries[1].mean_fx_per_nm > 0


def test_sim_view_saves_headlessly(run_cli, tmp_path):
    out = tmp_path / "m.rrd"
    result = run_cli(
        "sim", "view", "-c", "retracted-E", "--rerun-save", str(out), "--resolution-mm", "2"
    )
    assert result.exit_code == 0, result.stderr
    assert "retracted-E: usable area 0.067" in result.stdout
    assert f"file {out}" in result.stdout
    assert paths.model("retracted-E", "leg/links") in read_rrd(out, timeline="pose").entities


def test_sim_view_refuses_unknown_presets_and_bad_strides(run_cli, tmp_path):
    result = run_cli("sim", "view", "-c", "baselin", "--save", str(tmp_path / "x.rrd"))
    assert result.exit_code == 2
    assert "unknown configuration 'baselin' (did you mean 'baseline'?)" in result.stderr
    result = run_cli("sim", "view", "--stride-mm", "0", "--save", str(tmp_path / "x.rrd"))
    assert result.exit_code == 2 and "--stride-mm must be > 0" in result.stderr
    assert not list(tmp_path.iterdir())


def test_sim_view_without_save_spawns_a_viewer(run_cli, monkeypatch):
    seen = {}

    def fake_show(configs, target, options):
        seen.update(configs=configs, target=target)
        return []

    monkeypatch.setattr("benchrig.viz.show_model", fake_show)
    result = run_cli("sim", "view")
    assert result.exit_code == 0, result.stderr
    assert seen["configs"] is None
    assert seen["target"].spawn and seen["target"].save is None
    assert seen["target"].bind == "127.0.0.1"

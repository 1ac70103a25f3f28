"""The design space (ranges, ids, exact preset lengths) and the scores of a batch of designs."""

import numpy as np
import pytest

from benchrig.design import (
    STATUS_NO_STANCE,
    STATUS_OK,
    STATUS_UNREACHABLE,
    DesignSpace,
    SweepSettings,
    evaluate_batch,
    parse_vary,
)
from benchrig.design.space import lengths_of, to_um
from benchrig.errors import InputError
from benchrig.model import PRESETS, best_stance, preset, workspace, workspace_area
from benchrig.model.workspace import workspaces

SETTINGS = SweepSettings(resolution_m=0.004)


def test_vary_parses_units_and_keeps_the_stop_inclusive():
    v = parse_vary("a=5cm:15cm:1cm")
    assert v.link == "A"
    assert v.values_um.tolist() == list(range(50_000, 150_001, 10_000))
    assert parse_vary("N=0:0.2:0.03").values_um[-1] == 180_000  # 0.2 is not on the step
    assert parse_vary("E=20 mm:20 mm:1 mm").values_um.tolist() == [20_000]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("Q=1cm:2cm:1cm", "LINK one of A, B, C, D, E, N"),
        ("A=1cm:2cm", "START:STOP:STEP"),
        ("A=1cm:2cm:0cm", "step must be > 0"),
        ("A=3cm:2cm:1cm", "stop is below the start"),
        ("B=0cm:2cm:1cm", "link B must be > 0"),
        ("N=-1cm:2cm:1cm", "link N must be >= 0"),
        ("A=1 furlong:2cm:1cm", "furlong"),
    ],
)
def test_bad_ranges_are_refused_with_the_reason(text, message):
    with pytest.raises(InputError, match=message):
        parse_vary(text)


def test_space_is_the_product_in_link_order_with_the_base_elsewhere():
    space = DesignSpace.build(
        "retracted-E", [parse_vary("N=0:2cm:1cm"), parse_vary("A=9cm:10cm:1cm")]
    )
    table = space.lengths_um()
    assert space.size == 6 and table.shape == (6, 6)
    # A varies slowest (link order), N fastest; B, C, D, E from the base preset.
    assert table[:, 0].tolist() == [90_000] * 3 + [100_000] * 3
    assert table[:, 5].tolist() == [0, 10_000, 20_000] * 2
    assert set(table[:, 4].tolist()) == {to_um(preset("retracted-E").E)}
    with pytest.raises(InputError, match="twice"):
        DesignSpace.build("baseline", [parse_vary("A=1cm:2cm:1cm"), parse_vary("A=1cm:3cm:1cm")])
    with pytest.raises(InputError, match="unknown configuration"):
        DesignSpace.build("basline", [])


def test_a_design_naming_a_preset_has_exactly_its_lengths():
    space = DesignSpace.build(
        "baseline", [parse_vary("B=15cm:30cm:5cm"), parse_vary("C=15cm:30cm:5cm")]
    )
    rows = {lengths_of(r) for r in space.lengths_um()}
    for name in ("baseline", "retracted-BC", "elongated-BC"):
        assert preset(name) in rows  # equality of floats, not approximate


def test_batched_workspaces_equal_single_workspaces_bit_for_bit():
    geometries = list(PRESETS.values())
    for single, batched in zip(
        (workspace(g, 0.004) for g in geometries),
        workspaces(geometries, 0.004, max_points=60_000),  # several groups
        strict=True,
    ):
        assert np.array_equal(single.usable, batched.usable)
        for name in ("max_fx_per_nm", "max_fy_per_nm", "condition"):
            assert np.array_equal(getattr(single, name), getattr(batched, name), equal_nan=True)


def test_scores_of_presets_are_the_models_own():
    names = ["baseline", "elongated-N"]
    table = np.array([[to_um(v) for v in preset(n).as_dict().values()] for n in names])
    rows = evaluate_batch(SETTINGS, np.array([7, 8]), table)
    assert rows["design_id"].tolist() == [7, 8]
    for i, name in enumerate(names):
        grid = workspace(preset(name), 0.004)
        assert rows["area_m2"][i] == workspace_area(preset(name), 0.004)
        stance = best_stance(
            preset(name), 0.08, kappa_max=6.0, grid=grid, clearance_m=0.03, refine_result=False
        )
        assert rows["stance_mean_fx_per_nm"][i] == stance.mean_fx_per_nm
        assert rows["stance_x_start_m"][i] == stance.x_start_m
        assert rows["stance_y_m"][i] == stance.y_m
        assert rows["median_condition"][i] == np.nanmedian(grid.condition[grid.usable])
        with np.errstate(invalid="ignore"):
            inside = grid.usable & (grid.condition <= 6.0)
        assert rows["max_fy_per_nm"][i] == np.max(grid.max_fy_per_nm[inside])
        assert rows["status"][i] == STATUS_OK and rows["reason"][i] == ""


def test_unreachable_and_no_stance_designs_say_why():
    far = [50_000, 50_000, 50_000, 50_000, 0, 600_000]  # the elbows can never meet
    rows = evaluate_batch(SETTINGS, np.array([0]), np.array([far]))
    assert rows["status"][0] == STATUS_UNREACHABLE and rows["area_m2"][0] == 0.0
    assert "no usable workspace" in rows["reason"][0]
    assert np.isnan(rows["stance_mean_fx_per_nm"][0])
    wide = SweepSettings(resolution_m=0.004, stride_m=0.5)
    base = [[to_um(v) for v in preset("baseline").as_dict().values()]]
    rows = evaluate_batch(wide, np.array([0]), np.array(base))
    assert rows["status"][0] == STATUS_NO_STANCE
    assert "no flat stance of 500 mm" in rows["reason"][0]
    assert rows["area_m2"][0] > 0.08

"""The usable workspace reproduces the paper's table; maps are consistent with point queries."""

import numpy as np
import pytest

from benchrig.model import (
    PAPER_WORKSPACE_AREAS_M2,
    PRESETS,
    inverse_kinematics,
    jacobian,
    max_force_per_nm,
    workspace,
)


@pytest.fixture(scope="module")
def grids():
    return {name: workspace(lengths, 0.001) for name, lengths in PRESETS.items()}


@pytest.mark.parametrize("name", list(PAPER_WORKSPACE_AREAS_M2))
def test_area_matches_the_paper_within_0_0002_m2(grids, name):
    assert grids[name].area_m2 == pytest.approx(PAPER_WORKSPACE_AREAS_M2[name], abs=0.0002)


def test_usable_means_both_elbows_above_the_foot(grids):
    grid = grids["baseline"]
    gx, gy = np.meshgrid(grid.xs, grid.ys)
    state = inverse_kinematics(grid.lengths, gx, gy)
    above = (state.elbow_b[..., 1] > gy) & (state.elbow_c[..., 1] > gy)
    assert np.array_equal(grid.usable, state.reachable & above)
    # Some reachable points are not usable (an elbow dips below the foot): the filter does work.
    assert np.count_nonzero(state.reachable & ~above) > 1000


def test_force_map_equals_point_queries(grids):
    grid = grids["elongated-N"]
    rows, cols = np.nonzero(grid.usable)
    rng = np.random.default_rng(3)
    for i in rng.choice(rows.size, size=25, replace=False):
        x, y = grid.xs[cols[i]], grid.ys[rows[i]]
        state = inverse_kinematics(grid.lengths, x, y)
        force = max_force_per_nm(jacobian(grid.lengths, state))
        assert grid.max_fx_per_nm[rows[i], cols[i]] == pytest.approx(float(force.fx_per_nm))
        assert grid.max_fy_per_nm[rows[i], cols[i]] == pytest.approx(float(force.fy_per_nm))


def test_maps_are_nan_outside_the_usable_workspace(grids):
    grid = grids["baseline"]
    assert np.isnan(grid.max_fx_per_nm[~grid.usable]).all()
    assert np.isnan(grid.condition[~grid.usable]).all()
    assert (grid.condition[grid.usable] >= 1.0 - 1e-9).all()


def test_coarser_grid_gives_nearly_the_same_area():
    fine = workspace(PRESETS["baseline"], 0.001, with_maps=False).area_m2
    coarse = workspace(PRESETS["baseline"], 0.004, with_maps=False).area_m2
    assert coarse == pytest.approx(fine, rel=0.03)

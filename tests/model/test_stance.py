"""Stance search: the best flat segment of a stride, checked against a brute-force search."""

import numpy as np
import pytest

from benchrig.errors import UnreachablePose
from benchrig.model import (
    best_stance,
    inverse_kinematics,
    jacobian,
    max_force_per_nm,
    preset,
    workspace,
)


def _brute_force(grid, span, kappa_max):
    best: tuple[float, int | None, int | None] = (-np.inf, None, None)
    for row in range(grid.usable.shape[0]):
        for col in range(grid.usable.shape[1] - span):
            cells = slice(col, col + span + 1)
            ok = grid.usable[row, cells]
            if kappa_max is not None:
                ok = ok & (grid.condition[row, cells] <= kappa_max)
            if ok.all():
                f = grid.max_fx_per_nm[row, cells]
                mean = (f.sum() - 0.5 * (f[0] + f[-1])) / span  # trapezoid along the stride
                if mean > best[0]:
                    best = (mean, row, col)
    return best


@pytest.mark.parametrize(("name", "kappa_max"), [("baseline", 10.0), ("elongated-N", None)])
def test_best_stance_matches_brute_force(name, kappa_max):
    lengths = preset(name)
    grid = workspace(lengths, 0.005)
    stance = best_stance(lengths, 0.08, kappa_max=kappa_max, grid=grid, refine_result=False)
    assert not stance.refined
    mean, row, col = _brute_force(grid, 16, kappa_max)
    assert stance.mean_fx_per_nm == pytest.approx(mean)
    assert stance.y_m == pytest.approx(grid.ys[row])
    ends = sorted([stance.x_start_m, stance.x_end_m])
    assert ends == pytest.approx([grid.xs[col], grid.xs[col + 16]])


def test_stance_lies_inside_the_usable_workspace_and_starts_where_it_says():
    lengths = preset("retracted-BC")
    stance = best_stance(lengths, 0.08, resolution_m=0.002, kappa_max=8.0, direction=-1)
    assert stance.x_start_m > stance.x_end_m  # direction -1 sweeps towards -x
    xs = np.linspace(stance.x_end_m, stance.x_start_m, 41)
    path = inverse_kinematics(lengths, xs, np.full_like(xs, stance.y_m))
    assert path.usable.all()
    forces = max_force_per_nm(jacobian(lengths, path))
    assert forces.fx_per_nm.mean() == pytest.approx(stance.mean_fx_per_nm, rel=0.02)
    assert np.asarray(stance.start.foot) == pytest.approx([stance.x_start_m, stance.y_m])
    assert stance.max_condition <= 8.0


def test_a_stride_wider_than_the_workspace_is_refused():
    with pytest.raises(UnreachablePose, match="no flat stance of 600 mm"):
        best_stance(preset("baseline"), 0.6, resolution_m=0.005)


# --- resolution-converged stances (issue 12, item 4) ---------------------------------------

PAPER_CONFIGS = ("baseline", "retracted-BC", "elongated-N")
#: (clearance m, direction): the shipped pull_force settings (no clearance, towards -x), and a
#: 30 mm swing clearance starting from either end.
SETTINGS = ((0.0, -1), (0.03, -1), (0.03, 1))


@pytest.fixture(scope="module")
def grids_1mm_05mm():
    return {
        name: (workspace(preset(name), 0.001), workspace(preset(name), 0.0005))
        for name in PAPER_CONFIGS
    }


@pytest.mark.parametrize("name", PAPER_CONFIGS)
@pytest.mark.parametrize(("clearance_m", "direction"), SETTINGS)
def test_refined_stance_agrees_between_1mm_and_05mm_grids(
    grids_1mm_05mm, name, clearance_m, direction
):
    lengths = preset(name)
    coarse, fine = (
        best_stance(
            lengths, 0.08, kappa_max=6.0, grid=g, clearance_m=clearance_m, direction=direction
        )
        for g in grids_1mm_05mm[name]
    )
    assert coarse.refined and fine.refined
    assert abs(coarse.x_start_m - fine.x_start_m) <= 0.001
    assert abs(coarse.y_m - fine.y_m) <= 0.001
    assert coarse.start_fx_per_nm == pytest.approx(fine.start_fx_per_nm, rel=0.02)
    assert coarse.end_fx_per_nm == pytest.approx(fine.end_fx_per_nm, rel=0.02)
    # The ends' forces are the model's own at those poses, and the direction picks the start.
    assert (coarse.x_start_m > coarse.x_end_m) == (direction < 0)
    start_fx = max_force_per_nm(jacobian(lengths, coarse.start)).fx_per_nm
    assert coarse.start_fx_per_nm == pytest.approx(float(start_fx))


def test_the_grid_alone_misses_the_converged_start_force(grids_1mm_05mm):
    """Why the refinement exists: at the shipped settings the 1 mm grid's stance starts where
    the force differs from the converged one by more than the 2 % the issue allows."""
    lengths = preset("baseline")
    grid = grids_1mm_05mm["baseline"][0]
    raw = best_stance(lengths, 0.08, kappa_max=6.0, grid=grid, refine_result=False)
    refined = best_stance(lengths, 0.08, kappa_max=6.0, grid=grid)
    assert abs(raw.start_fx_per_nm / refined.start_fx_per_nm - 1.0) > 0.02
    assert refined.mean_fx_per_nm > raw.mean_fx_per_nm


@pytest.mark.parametrize(("name", "clearance_m"), [("baseline", 0.0), ("elongated-N", 0.03)])
def test_refined_stance_is_allowed_and_locally_optimal(grids_1mm_05mm, name, clearance_m):
    from benchrig.model.stance_refine import StanceProblem

    lengths = preset(name)
    grid = grids_1mm_05mm[name][0]
    stance = best_stance(lengths, 0.08, kappa_max=6.0, grid=grid, clearance_m=clearance_m)
    x_left = min(stance.x_start_m, stance.x_end_m)
    # Every point of the stance and of the swing band above it is usable at kappa <= 6.
    xs, ys = np.meshgrid(
        np.linspace(x_left, x_left + 0.08, 161), stance.y_m + np.linspace(0, clearance_m, 31)
    )
    problem = StanceProblem(lengths, 0.08, "-+", 6.0 + 1e-9, clearance_m)
    ok, _, kappa = problem.evaluate(xs, ys)
    assert ok.all(), f"max kappa {np.nanmax(kappa):.4f}"
    # No better stance 0.2 mm above or below (the x position re-optimised at each height).
    for dy in (-2e-4, 2e-4):
        _, mean = problem.best_left_end(
            stance.y_m + dy, x_left + 0.04, x_left - 3e-3, x_left + 3e-3
        )
        assert mean <= stance.mean_fx_per_nm + 1e-9
    # And at least as good as the grid's best stance (trapezoid vs exact quadrature aside).
    grid_stance = best_stance(
        lengths, 0.08, kappa_max=6.0, grid=grid, clearance_m=clearance_m, refine_result=False
    )
    assert stance.mean_fx_per_nm >= grid_stance.mean_fx_per_nm * (1 - 2e-3)


def test_abs_simpson_integrates_through_a_kink_exactly():
    from benchrig.model.stance_refine import abs_simpson

    x = np.linspace(0.0, 1.0, 101)
    # |x - c| is piecewise linear with its kink between nodes: exact for the quadratic rule.
    c = 0.30371
    assert abs_simpson(x - c) * 0.01 == pytest.approx((c**2 + (1 - c) ** 2) / 2, rel=1e-12)
    # A smooth integrand with sign changes converges at Simpson's order.
    fine = np.linspace(0.0, 1.0, 200_001)
    exact = np.trapezoid(np.abs(np.cos(5 * fine)), fine)
    assert abs_simpson(np.cos(5 * x)) * 0.01 == pytest.approx(exact, rel=1e-6)

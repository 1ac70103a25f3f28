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
                mean = grid.max_fx_per_nm[row, cells].mean()
                if mean > best[0]:
                    best = (mean, row, col)
    return best


@pytest.mark.parametrize(("name", "kappa_max"), [("baseline", 10.0), ("elongated-N", None)])
def test_best_stance_matches_brute_force(name, kappa_max):
    lengths = preset(name)
    grid = workspace(lengths, 0.005)
    stance = best_stance(lengths, 0.08, kappa_max=kappa_max, grid=grid)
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

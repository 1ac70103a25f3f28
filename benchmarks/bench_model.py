"""Model benchmarks: the nine-preset workspace table with max-F_x maps through the CLI, and the
vectorised IK against a straightforward per-point Python loop of the same maths."""

from __future__ import annotations

import math
import statistics
import subprocess
import sys
import time

import numpy as np

from benchrig.model import (
    UnreachablePose,
    best_stance,
    inverse_kinematics,
    preset,
    propagate,
    state_at_pose,
    workspace,
)


def _scalar_calls(lengths, xs, ys):
    """The straightforward loop: the same IK called once per point with Python floats."""
    out = []
    for x, y in zip(xs, ys, strict=True):
        try:
            out.append(inverse_kinematics(lengths, x, y))
        except UnreachablePose:
            out.append(None)
    return out


def _loop_ik(lengths, xs, ys):
    """A hand-scalarised loop of the same maths with the math module (best case for Python)."""
    out = []
    arm = lengths.C + lengths.E
    for x, y in zip(xs, ys, strict=True):
        dx, dy = x - lengths.N, y
        r_d = math.hypot(dx, dy)
        cos_d = (lengths.D**2 + r_d**2 - arm**2) / (2 * lengths.D * r_d) if r_d else 2.0
        if abs(cos_d) > 1.0 + 1e-12:
            out.append(None)
            continue
        q_d = math.atan2(dy, dx) + math.acos(max(-1.0, min(1.0, cos_d)))
        cx, cy = lengths.N + lengths.D * math.cos(q_d), lengths.D * math.sin(q_d)
        ex, ey = (lengths.C * x + lengths.E * cx) / arm, (lengths.C * y + lengths.E * cy) / arm
        r_a = math.hypot(ex, ey)
        cos_a = (lengths.A**2 + r_a**2 - lengths.B**2) / (2 * lengths.A * r_a) if r_a else 2.0
        if abs(cos_a) > 1.0 + 1e-12:
            out.append(None)
            continue
        q_a = math.atan2(ey, ex) - math.acos(max(-1.0, min(1.0, cos_a)))
        bx, by = lengths.A * math.cos(q_a), lengths.A * math.sin(q_a)
        q_b = math.atan2(ey - by, ex - bx)
        q_c = math.atan2(y - cy, x - cx)
        out.append((q_a, q_b, q_c, q_d))
    return out


def _best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times)


def _stance_and_uncertainty(repeats: int) -> dict[str, object]:
    """The refined stance against the grid's alone (same grid), and Monte Carlo against linear
    propagation (same states, default budget)."""
    lengths = preset("baseline")
    grid = workspace(lengths, 0.001)

    def stance(refine: bool) -> object:
        return best_stance(lengths, 0.08, kappa_max=6.0, grid=grid, refine_result=refine)

    grid_s, _ = _best_of(lambda: stance(False), repeats)
    refined_s, _ = _best_of(lambda: stance(True), max(2, repeats // 2))
    calibration = {"A": (math.radians(-90.0), 1), "D": (math.radians(-90.0), -1)}
    start = best_stance(lengths, 0.08, kappa_max=6.0, grid=grid).start_xy_m
    state = state_at_pose("baseline", lengths, start, 1.0, calibration, {"A": 0.78, "D": 0.78})
    linear_s, _ = _best_of(lambda: propagate(state), repeats)
    mc_s, _ = _best_of(lambda: propagate(state, method="monte-carlo"), 2)
    return {
        "stance_grid_1mm_s": round(grid_s, 4),
        "stance_refined_1mm_s": round(refined_s, 3),
        "stance_refine_cost_ratio": round(refined_s / grid_s, 1),
        "uncertainty_linear_s": round(linear_s, 4),
        "uncertainty_monte_carlo_20k_draws_s": round(mc_s, 3),
        "monte_carlo_vs_linear_cost_ratio": round(mc_s / linear_s, 1),
    }


def run(quick: bool = False) -> dict[str, object]:
    repeats = 3 if quick else 7
    cli = [sys.executable, "-m", "benchrig", "sim", "workspace", "--json"]
    subprocess.run(cli, check=True, capture_output=True)  # warm the file cache
    cli_best, cli_median = _best_of(
        lambda: subprocess.run(cli, check=True, capture_output=True), repeats
    )
    help_best, _ = _best_of(
        lambda: subprocess.run(
            [sys.executable, "-m", "benchrig", "--help"], check=True, capture_output=True
        ),
        repeats,
    )

    lengths = preset("baseline")
    # Points of the usable workspace (every one reachable), so no loop takes an early exit.
    grid = workspace(lengths, 0.002, with_maps=False)
    gx, gy = np.meshgrid(grid.xs, grid.ys)
    n = 20_000 if quick else 100_000
    xs, ys = np.resize(gx[grid.usable], n), np.resize(gy[grid.usable], n)
    vec_best, _ = _best_of(lambda: inverse_kinematics(lengths, xs, ys), repeats)
    xl, yl = xs.tolist(), ys.tolist()
    loop_best, _ = _best_of(lambda: _loop_ik(lengths, xl, yl), max(2, repeats // 2))
    n_scalar = n // 10
    scalar_s, _ = _best_of(lambda: _scalar_calls(lengths, xl[:n_scalar], yl[:n_scalar]), 1)
    scalar_s *= n / n_scalar
    check = inverse_kinematics(lengths, xs[:500], ys[:500])
    loop = _loop_ik(lengths, xl[:500], yl[:500])
    agree = all(
        p is not None and np.allclose(p, (check.q_a[i], check.q_b[i], check.q_c[i], check.q_d[i]))
        for i, p in enumerate(loop)
    )
    stance_figures = _stance_and_uncertainty(repeats)
    return {
        **stance_figures,
        "cli_workspace_9_presets_1mm_best_s": round(cli_best, 3),
        "cli_workspace_9_presets_1mm_median_s": round(cli_median, 3),
        "cli_workspace_target_s": 1.5,
        "cli_help_best_s": round(help_best, 3),
        "ik_points": n,
        "ik_vectorised_s": round(vec_best, 4),
        "ik_vectorised_points_per_s": round(n / vec_best),
        "ik_scalar_call_loop_s": round(scalar_s, 3),
        "ik_speedup_vs_scalar_call_loop": round(scalar_s / vec_best, 1),
        "ik_math_module_loop_s": round(loop_best, 4),
        "ik_speedup_vs_math_module_loop": round(loop_best / vec_best, 1),
        "ik_speedup_target": 50,
        "ik_loop_and_vectorised_agree": agree,
    }

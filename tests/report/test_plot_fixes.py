"""Plot details people could not see: motor A's current line drawn over D's (they coincide at
1 A), the reported-foot ring in a colour that shows on the map and on white, and a colour bar
that says where it is capped."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from benchrig.model import preset, workspace
from benchrig.plots.model_plots import draw_map
from benchrig.plots.ramps import RampCanvas, RampRepeat
from benchrig.plots.report_plots import ForceMapCanvas


def test_motor_a_current_is_drawn_over_motor_d():
    t = np.linspace(0.0, 1.0, 50)
    same = np.clip(t * 2, 0, 1)  # both motors at the same current
    canvas = RampCanvas()
    canvas.draw(
        "baseline",
        [RampRepeat("#1", 0.0, {"A": t, "D": t}, {"A": same, "D": same})],
        "svg",
    )
    (a, _), (d, _) = canvas.motor_lines["A"], canvas.motor_lines["D"]
    assert a.get_zorder() > d.get_zorder()  # on top
    assert d.get_linewidth() > a.get_linewidth()  # D shows around A where they coincide


def test_the_reported_foot_ring_is_not_white():
    grid = workspace(preset("baseline"), 0.004)
    without = ForceMapCanvas().draw(grid, "baseline", None, None, "svg")
    with_foot = ForceMapCanvas().draw(grid, "baseline", None, (0.03, -0.14), "svg")
    assert b"#ff00ff" not in without
    assert b"stroke: #ff00ff" in with_foot  # the ring: magenta, seen on viridis and on white


def test_a_capped_colour_bar_says_so():
    grid = workspace(preset("baseline"), 0.004)
    fig = Figure()
    ax = fig.add_subplot()
    scale = draw_map(ax, grid, grid.max_fx_per_nm, "viridis", "N/(N·m)")
    finite = grid.max_fx_per_nm[np.isfinite(grid.max_fx_per_nm)]
    assert scale.capped and scale.vmax < finite.max()
    bar = fig.axes[-1]
    assert f"colours capped at {scale.vmax:.3g}" in bar.get_ylabel()

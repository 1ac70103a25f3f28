"""Blueprints: the panels of a run and of the model view, laid out the same way every time.

Views list their entities explicitly (no automatic views, no automatic layout), so a live run,
a replay and a rebuilt file open with the same layout whatever data arrived first.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from benchrig.viz import paths
from benchrig.viz.context import LEG_MOTORS


def _motor_series(motors: Sequence[str]) -> list[rrb.TimeSeriesView]:
    views: list[rrb.TimeSeriesView] = []
    for quantity, title in (
        ("current", "Current {m}: commanded vs reported (A)"),
        ("torque", "Torque {m}: commanded vs reported (N·m)"),
    ):
        views.extend(
            rrb.TimeSeriesView(
                name=title.format(m=m),
                origin=paths.motor(m, quantity),
                contents=["$origin/**"],
            )
            for m in motors
        )
    return views


def run_blueprint(motors: Sequence[str] = LEG_MOTORS) -> rrb.Blueprint:
    """The run views: leg and workspace, protocol lanes and logs on the left; time series and
    the motors' command kinds on the right."""
    leg = rrb.Spatial2DView(name="Leg (paper frame, m)", origin="/", contents=[f"{paths.LEG}/**"])
    lanes = rrb.StateTimelineView(
        name="Protocol",
        origin="/",
        contents=[
            paths.CONFIGURATION_LANE,
            paths.STEP_LANE,
            paths.REPEAT_LANE,
            paths.PROMPT_LANE,
        ],
    )
    logs = rrb.TextLogView(name="Log", origin="/log", contents=["$origin/**"])
    series: list[rrb.TimeSeriesView] = [
        *_motor_series(motors),
        rrb.TimeSeriesView(
            name="Joint angles (rad)",
            origin="/",
            contents=[paths.motor(m, "joint_angle/**") for m in motors],
        ),
        rrb.TimeSeriesView(
            name="Scale force: measured vs predicted (N)",
            origin="/scale",
            contents=["$origin/**"],
        ),
        rrb.TimeSeriesView(
            name="Motor temperatures (°C)",
            origin="/",
            contents=[paths.motor(m, "temperature") for m in motors],
        ),
        rrb.TimeSeriesView(name="Stage axes (mm)", origin="/stage", contents=["$origin/**"]),
    ]
    modes = rrb.StateTimelineView(
        name="Motor command kinds",
        origin="/",
        contents=[paths.motor(m, "mode") for m in motors],
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(leg, lanes, logs, row_shares=[3.0, 1.6, 1.2]),
            rrb.Grid(*series, modes, grid_columns=3),
            column_shares=[2.0, 3.0],
        ),
        auto_layout=False,
        auto_views=False,
    )


def model_blueprint(configs: Sequence[str]) -> rrb.Blueprint:
    """The model view: one 2D panel per preset side by side, and F_x along the stances."""
    panels = [
        rrb.Spatial2DView(name=name, origin="/", contents=[paths.model(name, "**")])
        for name in configs
    ]
    columns = 3 if len(panels) > 4 else max(1, len(panels))
    force = rrb.TimeSeriesView(
        name="Max |F_x| along each stance (N per N·m)",
        origin="/",
        contents=[paths.model(name, "stance_fx") for name in configs],
    )
    notes = rrb.TextDocumentView(name="Presets", origin=f"{paths.MODEL}/summary")
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Grid(*panels, grid_columns=columns),
            rrb.Horizontal(force, notes, column_shares=[3.0, 2.0]),
            row_shares=[4.0, 1.5],
        ),
        auto_layout=False,
        auto_views=False,
    )

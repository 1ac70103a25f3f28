"""The static styling of the run views: colours, names, sizes and the leg's y-flip, logged once
before any data, the same live and rebuilt (so both recordings match)."""

from __future__ import annotations

from collections.abc import Sequence

import rerun as rr

from benchrig.viz import paths, style
from benchrig.viz.leg import link_strips_style


def log_static_styles(
    rec: rr.RecordingStream,
    motors: Sequence[str],
    stage_axes: Sequence[str],
    legs: Sequence[str] = ("",),
) -> None:
    """Every static style of the run views: the leg (each of several), the overlays, each
    motor's series, the scale and the stage axes."""
    rec.log(paths.LEG, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    for leg in legs:
        _static_leg(rec, leg)
    _static_overlays(rec)
    for motor in motors:
        _static_motor(rec, motor)
    _static_scale_and_stage(rec, stage_axes)


def _static_leg(rec: rr.RecordingStream, leg: str = "") -> None:
    """A leg's links, joints and feet."""
    ui = rr.components.Radius.ui_points
    rec.log(paths.leg(leg, "links"), link_strips_style(), static=True)
    rec.log(
        paths.leg(leg, "joints"),
        rr.Points2D.from_fields(
            colors=[style.JOINT_RGB],
            labels=list(style.JOINT_ORDER),
            show_labels=False,
            radii=ui(style.JOINT_RADIUS_UI),
            draw_order=style.DRAW_JOINTS,
        ),
        static=True,
    )
    for entity, colour, label in (
        (paths.leg(leg, "foot/measured"), style.FOOT_MEASURED_RGB, "foot (measured)"),
        (paths.FOOT_TARGET, style.FOOT_TARGET_RGB, "foot target"),
    ):
        rec.log(
            entity,
            rr.Points2D.from_fields(
                colors=[colour],
                labels=[label],
                show_labels=False,
                radii=ui(style.FOOT_RADIUS_UI),
                draw_order=style.DRAW_FOOT,
            ),
            static=True,
        )


def _static_overlays(rec: rr.RecordingStream) -> None:
    """The force arrows, the workspace outline and the stance."""
    ui = rr.components.Radius.ui_points
    for entity, colour in (
        (paths.FORCE_PREDICTED, style.FORCE_PREDICTED_RGB),
        (paths.FORCE_MEASURED, style.FORCE_MEASURED_RGB),
    ):
        rec.log(
            entity,
            rr.Arrows2D.from_fields(
                colors=[colour], radii=ui(style.ARROW_RADIUS_UI), draw_order=style.DRAW_FORCES
            ),
            static=True,
        )
    rec.log(
        paths.WORKSPACE_OUTLINE,
        rr.LineStrips2D.from_fields(
            colors=[style.OUTLINE_RGB],
            radii=ui(style.OUTLINE_WIDTH_UI / 2),
            draw_order=style.DRAW_OUTLINE,
        ),
        static=True,
    )
    rec.log(
        paths.STANCE,
        rr.LineStrips2D.from_fields(
            colors=[style.STANCE_RGB],
            radii=ui(style.OUTLINE_WIDTH_UI),
            draw_order=style.DRAW_STANCE,
        ),
        static=True,
    )


def _static_motor(rec: rr.RecordingStream, motor: str) -> None:
    """A motor's current, torque and joint-angle series, commanded and reported, and its
    temperature."""
    commanded, reported = style.MOTOR_RGB.get(motor, style.DEFAULT_MOTOR_RGB)
    for quantity, unit in (("current", "A"), ("torque", "N·m"), ("joint_angle", "rad")):
        for which, colour, width in (("commanded", commanded, 1.5), ("reported", reported, 2.0)):
            rec.log(
                paths.motor(motor, f"{quantity}/{which}"),
                rr.SeriesLines(
                    colors=[colour], widths=[width], names=[f"{motor} {which} ({unit})"]
                ),
                static=True,
            )
    rec.log(
        paths.motor(motor, "temperature"),
        rr.SeriesLines(colors=[reported], widths=[2.0], names=[f"{motor} (°C)"]),
        static=True,
    )


def _static_scale_and_stage(rec: rr.RecordingStream, stage_axes: Sequence[str]) -> None:
    """The scale's measured and predicted points (readings of a display: not a line across
    the pauses) and the stage axes' series."""
    rec.log(
        paths.SCALE_MEASURED,
        rr.SeriesPoints(
            colors=[style.SCALE_MEASURED_RGB],
            markers=["circle"],
            marker_sizes=[3.0],
            names=["scale, measured (N)"],
        ),
        static=True,
    )
    rec.log(
        paths.SCALE_PREDICTED,
        rr.SeriesPoints(
            colors=[style.SCALE_PREDICTED_RGB],
            markers=["diamond"],
            marker_sizes=[5.0],
            names=["scale, predicted (N)"],
        ),
        static=True,
    )
    for axis in stage_axes:
        colour = style.STAGE_RGB.get(axis, style.OUTLINE_RGB)
        for which, width in (("position", 2.0), ("target", 1.0)):
            rec.log(
                paths.stage(axis, which),
                rr.SeriesLines(colors=[colour], widths=[width], names=[f"{axis} {which} (mm)"]),
                static=True,
            )

"""The model in Rerun (``benchrig sim view``): presets side by side, no run needed.

Per preset: the usable workspace outline over its max-|F_x| heat map, the best flat stance of
a stride (``benchrig.model.best_stance``), and the leg walking that stance on the ``pose``
timeline with the largest |F_x| it can push at each pose (torques at ±1 N·m, as an arrow and
as a series). Everything in the paper's frame, metres.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr

from benchrig.errors import UnreachablePose
from benchrig.model import (
    PAPER_WORKSPACE_AREAS_M2,
    PRESET_ORDER,
    LinkLengths,
    best_stance,
    foot_force,
    inverse_kinematics,
    jacobian,
    max_force_per_nm,
    preset,
)
from benchrig.viz import paths, style
from benchrig.viz.blueprint import model_blueprint
from benchrig.viz.leg import drawing_from_state, link_strips_style, workspace_grid, workspace_layer
from benchrig.viz.stream import APPLICATION_ID, ViewerTarget, open_recording

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ModelViewOptions:
    """What the model view computes for each preset."""

    stride_m: float = 0.08
    kappa_max: float | None = 10.0
    resolution_m: float = 0.001
    poses: int = 21

    def __post_init__(self) -> None:
        if not self.stride_m > 0:
            raise ValueError(f"stride must be > 0 m, got {self.stride_m!r}")
        if not self.resolution_m > 0:
            raise ValueError(f"resolution must be > 0 m, got {self.resolution_m!r}")
        if self.poses < 2:
            raise ValueError(f"poses must be at least 2, got {self.poses!r}")


@dataclass(frozen=True)
class PresetSummary:
    """One preset as drawn: its area, and its stance (None when no stance fits)."""

    name: str
    lengths: LinkLengths
    area_m2: float
    paper_area_m2: float | None
    stance_y_m: float | None
    stance_x_m: tuple[float, float] | None
    mean_fx_per_nm: float | None
    note: str = ""


def _pose_column(count: int) -> rr.TimeColumn:
    return rr.TimeColumn(paths.POSE_TIMELINE, sequence=np.arange(count, dtype=np.int64))


def _log_static_space(
    rec: rr.RecordingStream, name: str, lengths: LinkLengths, res: float
) -> float:
    ui = rr.components.Radius.ui_points
    layer = workspace_layer(lengths, res)
    rec.log(paths.model(name), rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
    rec.log(
        paths.model(name, "workspace/max_fx"),
        rr.Image(layer.image, color_model="RGBA", draw_order=style.DRAW_MAP),
        rr.Transform3D(
            translation=[*layer.translation_m, 0.0], scale=[layer.pixel_m, layer.pixel_m, 1.0]
        ),
        static=True,
    )
    rec.log(
        paths.model(name, "workspace/outline"),
        rr.LineStrips2D(
            list(layer.outline),
            colors=[style.OUTLINE_RGB],
            radii=ui(style.OUTLINE_WIDTH_UI / 2),
            draw_order=style.DRAW_OUTLINE,
        ),
        static=True,
    )
    rec.log(
        paths.model(name, "leg/links"),
        link_strips_style(),
        static=True,
    )
    rec.log(
        paths.model(name, "leg/joints"),
        rr.Points2D.from_fields(
            colors=[style.JOINT_RGB], radii=ui(style.JOINT_RADIUS_UI), draw_order=style.DRAW_JOINTS
        ),
        static=True,
    )
    rec.log(
        paths.model(name, "leg/foot"),
        rr.Points2D.from_fields(
            colors=[style.FOOT_MEASURED_RGB],
            radii=ui(style.FOOT_RADIUS_UI),
            draw_order=style.DRAW_FOOT,
        ),
        static=True,
    )
    rec.log(
        paths.model(name, "force"),
        rr.Arrows2D.from_fields(
            colors=[style.FORCE_PREDICTED_RGB],
            radii=ui(style.ARROW_RADIUS_UI),
            draw_order=style.DRAW_FORCES,
        ),
        static=True,
    )
    rec.log(
        paths.model(name, "stance_fx"),
        rr.SeriesLines(names=[name], widths=[2.0]),
        static=True,
    )
    return layer.area_m2


def log_preset(
    rec: rr.RecordingStream, name: str, lengths: LinkLengths, options: ModelViewOptions
) -> PresetSummary:
    """Draw one preset's space under ``/model/<name>``: maps, stance, the leg along it."""
    area = _log_static_space(rec, name, lengths, options.resolution_m)
    paper = PAPER_WORKSPACE_AREAS_M2.get(name)
    grid = workspace_grid(lengths, options.resolution_m)
    try:
        stance = best_stance(lengths, options.stride_m, kappa_max=options.kappa_max, grid=grid)
    except UnreachablePose as err:
        log.info("%s: %s", name, err)
        return PresetSummary(name, lengths, area, paper, None, None, None, str(err))
    rec.log(
        paths.model(name, "stance"),
        rr.LineStrips2D(
            [[(stance.x_start_m, stance.y_m), (stance.x_end_m, stance.y_m)]],
            colors=[style.STANCE_RGB],
            radii=rr.components.Radius.ui_points(style.OUTLINE_WIDTH_UI),
            draw_order=style.DRAW_STANCE,
        ),
        static=True,
    )
    xs = np.linspace(stance.x_start_m, stance.x_end_m, options.poses)
    ys = np.full_like(xs, stance.y_m)
    state = inverse_kinematics(lengths, xs, ys, grid.mode)
    drawing = drawing_from_state(lengths, state)
    jac = jacobian(lengths, state)
    forces = max_force_per_nm(jac)
    vector = foot_force(jac, forces.signs_x[:, 0], forces.signs_x[:, 1])  # N per N·m
    count = len(xs)
    index = [_pose_column(count)]
    rec.send_columns(
        paths.model(name, "leg/links"),
        indexes=index,
        columns=rr.LineStrips2D.columns(
            strips=drawing.strips.reshape(count * 6, 2, 2).astype(np.float32)
        ).partition(np.full(count, 6)),
    )
    rec.send_columns(
        paths.model(name, "leg/joints"),
        indexes=index,
        columns=rr.Points2D.columns(positions=drawing.joints.reshape(count * 5, 2)).partition(
            np.full(count, 5)
        ),
    )
    rec.send_columns(
        paths.model(name, "leg/foot"),
        indexes=index,
        columns=rr.Points2D.columns(positions=drawing.foot),
    )
    rec.send_columns(
        paths.model(name, "force"),
        indexes=index,
        columns=rr.Arrows2D.columns(
            origins=drawing.foot,
            vectors=vector * style.ARROW_M_PER_N,
            labels=[f"{v:.1f} N per N·m" for v in forces.fx_per_nm.tolist()],
        ),
    )
    rec.send_columns(
        paths.model(name, "stance_fx"),
        indexes=index,
        columns=rr.Scalars.columns(scalars=forces.fx_per_nm),
    )
    return PresetSummary(
        name,
        lengths,
        area,
        paper,
        stance.y_m,
        (stance.x_start_m, stance.x_end_m),
        stance.mean_fx_per_nm,
    )


def summary_markdown(summaries: Sequence[PresetSummary], options: ModelViewOptions) -> str:
    """The presets as a Markdown table (areas beside the paper's, stances, forces)."""
    ceiling = "" if options.kappa_max is None else f", condition number <= {options.kappa_max:g}"
    lines = [
        f"Stance: flat, stride {options.stride_m * 1000:g} mm{ceiling}; grid "
        f"{options.resolution_m * 1000:g} mm. Arrows: the largest |F_x| at ±1 N·m "
        f"({style.ARROW_M_PER_N * 1000:g} mm per N).",
        "",
        "| preset | A B C D E N (cm) | area (m²) | paper (m²) | stance y (m) "
        "| mean max F_x (N/N·m) |",
        "|---|---|---|---|---|---|",
    ]
    for s in summaries:
        cm = " ".join(f"{v * 100:g}" for v in s.lengths.as_dict().values())
        paper = f"{s.paper_area_m2:.4f}" if s.paper_area_m2 is not None else "-"
        y = f"{s.stance_y_m:.3f}" if s.stance_y_m is not None else s.note or "-"
        fx = f"{s.mean_fx_per_nm:.2f}" if s.mean_fx_per_nm is not None else "-"
        lines.append(f"| {s.name} | {cm} | {s.area_m2:.4f} | {paper} | {y} | {fx} |")
    return "\n".join(lines)


def show_model(
    configs: Sequence[str] | None,
    target: ViewerTarget,
    options: ModelViewOptions | None = None,
    *,
    application_id: str = APPLICATION_ID,
) -> list[PresetSummary]:
    """Draw the presets named in ``configs`` (None: all nine) and send them to ``target``."""
    options = options or ModelViewOptions()
    names = list(configs) if configs else list(PRESET_ORDER)
    geometries = [(name, preset(name)) for name in names]  # unknown names fail before any output
    summaries: list[PresetSummary] = []
    with open_recording(
        target, model_blueprint(names), application_id=f"{application_id}_model", name="model"
    ) as recording:
        for name, lengths in geometries:
            summaries.append(log_preset(recording.rec, name, lengths, options))
        recording.rec.log(
            f"{paths.MODEL}/summary",
            rr.TextDocument(summary_markdown(summaries, options), media_type="text/markdown"),
            static=True,
        )
    return summaries

"""The one translation layer: benchrig log messages -> Rerun entities, live or from a log.

``Translator.feed(rec, batch)`` takes a batch of messages as columns per topic (``Columns``) and
sends everything it derives with ``send_columns``. It keeps the little state that crosses a
batch boundary (last joint angles, geometries in effect, last command kind, open prompt), and
every lookup is by log time ("the latest value at or before t"), so a whole log fed as one
batch and the same messages fed live in many small batches in log-time order give the same
entities with the same values. The live sink and ``rebuild_from_log`` both use this class.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import rerun as rr
from numpy.typing import NDArray

from benchrig.model import LINK_NAMES, LinkLengths
from benchrig.model.legs import joint_map
from benchrig.record import schemas
from benchrig.viz import paths, style
from benchrig.viz.columns import Columns, FloatArray, IntArray
from benchrig.viz.context import LEG_MOTORS, RunContext
from benchrig.viz.events import (
    PromptFields,
    ProtocolRows,
    StepFields,
    ended_text,
    error_text,
    merged_events,
    started_text,
)
from benchrig.viz.leg import LegDrawing, draw_leg, workspace_layer
from benchrig.viz.send import send_row, send_scalars, send_states, send_texts, time_column
from benchrig.viz.static import log_static_styles

#: Command kinds that are mode frames, not MIT torque commands (no torque series point).
MODE_FRAMES = frozenset({"enable", "disable", "zero"})
#: Steps whose start ends the force picture (the foot moves or is let go): arrows cleared.
CLEAR_FORCES_AT = frozenset({"release", "set_geometry", "pose", "follow_path"})
#: Steps whose start makes the foot target and stance stale (another geometry comes).
CLEAR_TARGET_AT = frozenset({"set_geometry"})
#: Stage axes that get series styling up front (so live and rebuilt recordings match).
STAGE_AXES: tuple[str, ...] = ("N", "B", "C")

_LEVELS = {"info": "INFO", "warning": "WARN", "error": "ERROR", "debug": "DEBUG"}


@dataclass(frozen=True)
class ViewOptions:
    """How the run views are drawn; live and rebuild must use the same options to match."""

    #: The leg is drawn at most this often (first motor reply in each period); None: every
    #: reply. 100 Hz is smoother than the viewer redraws and keeps a long run light.
    leg_rate_hz: float | None = 100.0
    #: Grid of the workspace outline and heat map (the paper's table reproduces at 1 mm).
    workspace_resolution_m: float = 0.001
    #: Length of the force arrows, m per N.
    arrow_m_per_n: float = style.ARROW_M_PER_N
    #: Forward-kinematics assembly of the measured leg.
    branch: str = "down"

    def __post_init__(self) -> None:
        if self.leg_rate_hz is not None and not self.leg_rate_hz > 0:
            raise ValueError(f"leg_rate_hz must be > 0 Hz or None, got {self.leg_rate_hz!r}")
        if not self.workspace_resolution_m > 0:
            raise ValueError(
                f"workspace_resolution_m must be > 0 m, got {self.workspace_resolution_m!r}"
            )


@dataclass
class _Carry:
    """State that crosses batch boundaries."""

    joint: dict[str, float] = field(default_factory=dict)  # motor -> last angle (NaN: none)
    leg_bin: dict[str, int] = field(default_factory=dict)  # per leg
    geometry_ns: list[int] = field(default_factory=list)
    geometry: list[LinkLengths | None] = field(default_factory=list)  # None: not drawable
    command_kind: dict[str, str | None] = field(default_factory=dict)
    motor_error: dict[str, int] = field(default_factory=dict)
    repeat: str = ""
    #: Since when the operator may have been waiting: the last step start or prompt answer.
    wait_from_ns: int | None = None
    #: Per scalar entity: whether its last row had a value (else the line is broken there).
    series_kept: dict[str, bool] = field(default_factory=dict)


@dataclass
class _Texts:
    """Text-log rows gathered during one batch, per entity."""

    rows: dict[str, list[tuple[int, str, str]]] = field(default_factory=dict)

    def add(self, entity: str, time_ns: int, level: str, text: str) -> None:
        self.rows.setdefault(entity, []).append((time_ns, level, text))

    def send(self, rec: rr.RecordingStream) -> None:
        for entity, rows in self.rows.items():
            send_texts(
                rec, entity, [r[0] for r in rows], [r[2] for r in rows], [r[1] for r in rows]
            )


class _Joints:
    """The leg motors' joint angles of one batch, looked up as "latest at or before t"."""

    def __init__(
        self,
        batch: Mapping[str, Columns],
        carry: dict[str, float],
        motors: Sequence[str] = LEG_MOTORS,
    ) -> None:
        self.times: dict[str, IntArray] = {}
        self.values: dict[str, FloatArray] = {}
        self.carry = carry
        self.motors = tuple(motors)
        for motor in self.motors:
            columns = batch.get(schemas.motor_state_topic(motor))
            if columns is not None and len(columns):
                self.times[motor] = columns.times_ns
                self.values[motor] = columns.num("joint_angle_rad")

    def all_times(self, motors: Iterable[str] | None = None) -> IntArray:
        """Every reply time of these motors (default: all) in this batch, sorted, once each."""
        chosen = (
            self.times if motors is None else {m: self.times[m] for m in motors if m in self.times}
        )
        parts = list(chosen.values())
        if not parts:
            return np.empty(0, dtype=np.int64)
        return np.unique(np.concatenate(parts))

    def at(self, motor: str, times_ns: IntArray) -> FloatArray:
        """Angle of ``motor`` in effect at each time (the carried one before this batch)."""
        if motor not in self.times:
            return np.full(len(times_ns), self.carry.get(motor, math.nan))
        index = np.searchsorted(self.times[motor], times_ns, side="right") - 1
        found = self.values[motor][np.clip(index, 0, None)]
        return np.where(index >= 0, found, self.carry.get(motor, math.nan))

    def last(self) -> dict[str, float]:
        """The angles in effect after this batch."""
        return {
            m: float(self.values[m][-1]) if m in self.values else self.carry.get(m, math.nan)
            for m in self.motors
        }


class Translator:
    """Turns batches of benchrig messages into Rerun entities (see the module docstring)."""

    def __init__(
        self, context: RunContext | None = None, options: ViewOptions | None = None
    ) -> None:
        self.context = context or RunContext()
        self.options = options or ViewOptions()
        self._carry = _Carry()
        self.rows_sent = 0

    # ------------------------------------------------------------------ static styling

    def log_static(self, rec: rr.RecordingStream) -> None:
        """Colours, names, sizes and the leg's y-flip: logged once, before any batch."""
        axes = (
            STAGE_AXES
            if self.context.legs == ("",)
            else tuple(f"{leg}.{axis}" for leg in self.context.legs for axis in STAGE_AXES)
        )
        log_static_styles(rec, self.context.motors, axes, self.context.legs)
        for i, leg in enumerate(self.context.legs):
            if leg:  # the legs of a biped side by side, in the frame of the first
                rec.log(
                    f"{paths.LEG}/{leg}",
                    rr.Transform3D(translation=[i * paths.LEG_SPACING_M, 0.0, 0.0]),
                    static=True,
                )

    # ------------------------------------------------------------------ batches

    def feed(self, rec: rr.RecordingStream, batch: Mapping[str, Columns]) -> None:
        """Translate one batch (messages of each topic in log-time order) and send it."""
        texts = _Texts()
        present = {topic: columns for topic, columns in batch.items() if len(columns)}
        if (geometry := present.get(schemas.PROTOCOL_GEOMETRY)) is not None:
            self._geometry(rec, geometry, texts)
        names = [m for leg in self.context.legs for m in joint_map(leg).values()]
        joints = _Joints(batch, self._carry.joint, names)
        for leg in self.context.legs:
            self._leg(rec, joints, leg)
        for topic, columns in present.items():
            self._device(rec, topic, columns, texts)
        if (scale := present.get(schemas.SCALE_SAMPLE)) is not None:
            self._scale(rec, scale, joints)
        if (prediction := present.get(schemas.MODEL_PREDICTION)) is not None:
            self._prediction(rec, prediction)
        self._protocol(
            rec, batch.get(schemas.PROTOCOL_STEP), batch.get(schemas.PROTOCOL_PROMPT), texts
        )
        if (events := present.get(schemas.RUN_EVENT)) is not None:
            self._events(events, texts)
        if (lifecycle := present.get(schemas.RUN_LIFECYCLE)) is not None:
            self._lifecycle(lifecycle, texts)
        texts.send(rec)
        self._carry.joint = joints.last()

    def _device(self, rec: rr.RecordingStream, topic: str, columns: Columns, texts: _Texts) -> None:
        """A motor's states or commands, or a stage axis's positions."""
        match topic.strip("/").split("/"):
            case ["motor", motor, "state"]:
                self._motor_state(rec, motor, columns, texts)
            case ["motor", motor, "command"]:
                self._motor_command(rec, motor, columns)
            case ["stage", axis, "position"]:
                self._stage(rec, axis, columns)

    def _scalars(
        self, rec: rr.RecordingStream, entity: str, times: IntArray, values: FloatArray
    ) -> None:
        rows, kept = send_scalars(
            rec, entity, times, values, self._carry.series_kept.get(entity, False)
        )
        self._carry.series_kept[entity] = kept
        self.rows_sent += rows

    # ------------------------------------------------------------------ geometry and leg

    def geometry_at(self, times_ns: IntArray) -> NDArray[np.int64]:
        """Index into the geometries seen so far in effect at each time (-1: none yet)."""
        if not self._carry.geometry_ns:
            return np.full(len(times_ns), -1, dtype=np.int64)
        starts = np.asarray(self._carry.geometry_ns, dtype=np.int64)
        return (np.searchsorted(starts, times_ns, side="right") - 1).astype(np.int64)

    def _geometry(self, rec: rr.RecordingStream, columns: Columns, texts: _Texts) -> None:
        lengths_by_link = {name: columns.num(f"lengths_m.{name}") for name in LINK_NAMES}
        names = columns.text("configuration")
        lanes_t: list[int] = []
        lanes: list[str] = []
        for row, time_ns in enumerate(columns.times_ns.tolist()):
            name = names[row] or "unnamed"
            try:
                lengths = LinkLengths(**{k: float(v[row]) for k, v in lengths_by_link.items()})
            except ValueError as err:  # GeometryError is a ValueError too
                # The leg is not drawn until a good geometry comes (the old one is gone).
                self._carry.geometry_ns.append(time_ns)
                self._carry.geometry.append(None)
                texts.add(paths.LOG_EVENTS, time_ns, "WARN", f"geometry {name} not drawn: {err}")
                continue
            self._carry.geometry_ns.append(time_ns)
            self._carry.geometry.append(lengths)
            lanes_t.append(time_ns)
            lanes.append(name)
            self._workspace(rec, time_ns, lengths, name, texts)
        send_states(rec, paths.CONFIGURATION_LANE, lanes_t, lanes)

    def _workspace(
        self, rec: rr.RecordingStream, time_ns: int, lengths: LinkLengths, name: str, texts: _Texts
    ) -> None:
        layer = workspace_layer(lengths, self.options.workspace_resolution_m)
        send_row(rec, paths.WORKSPACE_OUTLINE, time_ns, rr.LineStrips2D(list(layer.outline)))
        send_row(
            rec,
            paths.WORKSPACE_MAP,
            time_ns,
            rr.Image(layer.image, color_model="RGBA", draw_order=style.DRAW_MAP),
            rr.Transform3D(
                translation=[*layer.translation_m, 0.0],
                scale=[layer.pixel_m, layer.pixel_m, 1.0],
            ),
        )
        low, high = layer.fx_range_per_nm
        cm = " ".join(f"{k} {v * 100:g}" for k, v in lengths.as_dict().items())
        texts.add(
            paths.LOG_PROTOCOL,
            time_ns,
            "INFO",
            f"geometry {name}: {cm} cm; usable workspace {layer.area_m2:.4f} m²; heat map "
            f"max |F_x| {low:.1f} (dark) to {high:.1f} (yellow) N per N·m",
        )

    def _foot(self, times_ns: IntArray, q_a: FloatArray, q_d: FloatArray) -> LegDrawing:
        """FK at each time in the geometry in effect then; ``ok`` False where there is none."""
        n = len(times_ns)
        drawing = LegDrawing(
            np.full((n, 6, 2, 2), np.nan),
            np.full((n, 5, 2), np.nan),
            np.full((n, 2), np.nan),
            np.zeros(n, dtype=bool),
        )
        which = self.geometry_at(times_ns)
        for index in np.unique(which[which >= 0]).tolist():
            lengths = self._carry.geometry[index]
            if lengths is None:
                continue
            rows = which == index
            part = draw_leg(lengths, q_a[rows], q_d[rows], self.options.branch)
            drawing.strips[rows] = part.strips
            drawing.joints[rows] = part.joints
            drawing.foot[rows] = part.foot
            drawing.ok[rows] = part.ok
        return drawing

    def _leg(self, rec: rr.RecordingStream, joints: _Joints, leg: str = "") -> None:
        names = joint_map(leg)
        times = joints.all_times(names.values())
        if not len(times):
            return
        if self.options.leg_rate_hz is not None:
            period_ns = max(1, round(1e9 / self.options.leg_rate_hz))
            bins = times // period_ns
            previous = np.empty_like(bins)
            last_bin = self._carry.leg_bin.get(leg)
            previous[0] = -1 if last_bin is None else last_bin
            previous[1:] = bins[:-1]
            self._carry.leg_bin[leg] = int(bins[-1])
            times = times[bins != previous]
        drawing = self._foot(times, joints.at(names["A"], times), joints.at(names["D"], times))
        ok = drawing.ok
        drawing, times = drawing.select(ok), times[ok]
        count = len(drawing)
        if not count:
            return
        index = [time_column(times)]
        rec.send_columns(
            paths.leg(leg, "links"),
            indexes=index,
            columns=rr.LineStrips2D.columns(
                strips=drawing.strips.reshape(count * 6, 2, 2).astype(np.float32)
            ).partition(np.full(count, 6)),
        )
        rec.send_columns(
            paths.leg(leg, "joints"),
            indexes=index,
            columns=rr.Points2D.columns(positions=drawing.joints.reshape(count * 5, 2)).partition(
                np.full(count, 5)
            ),
        )
        rec.send_columns(
            paths.leg(leg, "foot/measured"),
            indexes=index,
            columns=rr.Points2D.columns(positions=drawing.foot),
        )
        self.rows_sent += 3 * count

    # ------------------------------------------------------------------ motors

    def _motor_state(
        self, rec: rr.RecordingStream, motor: str, columns: Columns, texts: _Texts
    ) -> None:
        times = columns.times_ns
        for quantity, name in (
            ("current/reported", "current_a"),
            ("torque/reported", "torque_nm"),
            ("joint_angle/reported", "joint_angle_rad"),
            ("temperature", "temperature_c"),
        ):
            self._scalars(rec, paths.motor(motor, quantity), times, columns.num(name))
        codes = columns.num("error")
        codes = np.where(np.isfinite(codes), codes, 0.0).astype(np.int64)
        previous = np.empty_like(codes)
        previous[0] = self._carry.motor_error.get(motor, 0)
        previous[1:] = codes[:-1]
        changed = np.flatnonzero(codes != previous).tolist()
        names = columns.text("error_name") if changed else []
        for row in changed:
            level, text = error_text(motor, int(codes[row]), names[row])
            texts.add(paths.LOG_EVENTS, int(times[row]), level, text)
        self._carry.motor_error[motor] = int(codes[-1])

    def _motor_command(self, rec: rr.RecordingStream, motor: str, columns: Columns) -> None:
        times = columns.times_ns
        kind_list = columns.text("kind")
        kinds = np.array(kind_list, dtype=object)
        self._scalars(rec, paths.motor(motor, "current/commanded"), times, columns.num("current_a"))
        torque = columns.num("torque_nm")
        mode_frame = np.array([kind in MODE_FRAMES for kind in kind_list], dtype=bool)
        self._scalars(
            rec, paths.motor(motor, "torque/commanded"), times, np.where(mode_frame, np.nan, torque)
        )
        calibration = self.context.calibration.get(motor)
        if calibration is not None:
            kp = columns.num("kp")
            with np.errstate(invalid="ignore"):
                positioned = (kp > 0) & ~mode_frame
            angle = calibration.link_angle(columns.num("position_rad"))
            self._scalars(
                rec,
                paths.motor(motor, "joint_angle/commanded"),
                times,
                np.where(positioned, angle, np.nan),
            )
        previous = np.empty_like(kinds)
        previous[0] = self._carry.command_kind.get(motor)
        previous[1:] = kinds[:-1]
        changed = np.flatnonzero(kinds != previous)
        self._carry.command_kind[motor] = kinds[-1]
        self.rows_sent += send_states(
            rec,
            paths.motor(motor, "mode"),
            times[changed].tolist(),
            [kinds[i] or "" for i in changed.tolist()],
        )

    def _stage(self, rec: rr.RecordingStream, axis: str, columns: Columns) -> None:
        for which, name in (("position", "position_mm"), ("target", "target_mm")):
            self._scalars(rec, paths.stage(axis, which), columns.times_ns, columns.num(name))

    # ------------------------------------------------------------------ forces

    def _arrows(
        self,
        rec: rr.RecordingStream,
        entity: str,
        times: IntArray,
        origins: FloatArray,
        vectors_n: FloatArray,
        labels: Sequence[str],
    ) -> None:
        keep = np.isfinite(origins).all(axis=1) & np.isfinite(vectors_n).all(axis=1)
        if not keep.any():
            return
        rec.send_columns(
            entity,
            indexes=[time_column(times[keep])],
            columns=rr.Arrows2D.columns(
                origins=origins[keep],
                vectors=vectors_n[keep] * self.options.arrow_m_per_n,
                labels=[labels[i] for i in np.flatnonzero(keep).tolist()],
            ),
        )
        self.rows_sent += int(keep.sum())

    def _scale(self, rec: rr.RecordingStream, columns: Columns, joints: _Joints) -> None:
        times = columns.times_ns
        force = columns.num("force_n")
        self._scalars(rec, paths.SCALE_MEASURED, times, force)
        foot = self._foot(times, joints.at("A", times), joints.at("D", times)).foot
        fx = self.context.scale_sign * force
        vectors = np.stack((fx, np.zeros_like(fx)), axis=1)
        self._arrows(
            rec, paths.FORCE_MEASURED, times, foot, vectors, [f"{v:.1f} N" for v in force.tolist()]
        )

    def _prediction(self, rec: rr.RecordingStream, columns: Columns) -> None:
        times = columns.times_ns
        self._scalars(rec, paths.SCALE_PREDICTED, times, columns.num("scale_force_n"))
        fx, fy = columns.num("fx_n"), columns.num("fy_n")
        foot = self._foot(times, columns.num("q_a_rad"), columns.num("q_d_rad")).foot
        labels = [f"F_x {x:.1f} N" for x in fx.tolist()]
        self._arrows(rec, paths.FORCE_PREDICTED, times, foot, np.stack((fx, fy), axis=1), labels)

    # ------------------------------------------------------------------ protocol and logs

    def _protocol(
        self,
        rec: rr.RecordingStream,
        steps: Columns | None,
        prompts: Columns | None,
        texts: _Texts,
    ) -> None:
        """Step and prompt events in time order: state lanes, log lines, foot targets and
        stances, and the force arrows cleared where the foot moves or is let go."""
        events = merged_events(steps, prompts)
        if not events:
            return
        rows = ProtocolRows()
        step = StepFields(steps) if steps is not None else None
        prompt = PromptFields(prompts) if prompts is not None else None
        for time_ns, source, row in events:
            if source == 1 and prompt is not None:
                self._prompt_event(prompt, row, time_ns, rows, texts)
            elif source == 0 and step is not None:
                self._step_event(step, row, time_ns, rows, texts)
        self.rows_sent += rows.send(rec)

    def _prompt_event(
        self, prompt: PromptFields, row: int, time_ns: int, rows: ProtocolRows, texts: _Texts
    ) -> None:
        # The message is written once answered: the wait ran from the step's start.
        question, answer = prompt.text[row] or "", prompt.answer[row] or ""
        rows.lane(paths.PROMPT_LANE, self._carry.wait_from_ns or time_ns, question or "prompt")
        rows.lane(paths.PROMPT_LANE, time_ns, "")
        self._carry.wait_from_ns = time_ns
        by = prompt.answered_by[row] or "operator"
        texts.add(paths.LOG_PROTOCOL, time_ns, "INFO", f"? {question} -> {answer} ({by})")

    def _step_event(
        self, step: StepFields, row: int, time_ns: int, rows: ProtocolRows, texts: _Texts
    ) -> None:
        index = step.index[row]
        kind, label = step.kind[row] or "step", step.label[row] or ""
        what = f"{kind}: {label}" if label else kind
        detail = step.detail[row] or ""
        if step.event[row] == "start":
            self._step_start(index, kind, what, step.repeat[row], time_ns, rows, texts)
        elif step.ok[row] is False:
            rows.lane(paths.STEP_LANE, time_ns, f"FAILED {what}")
            texts.add(paths.LOG_PROTOCOL, time_ns, "ERROR", f"x step {index} failed: {detail}")
        else:
            rows.lane(paths.STEP_LANE, time_ns, "")
            texts.add(paths.LOG_PROTOCOL, time_ns, "DEBUG", f"  step {index} done: {detail}")

    def _step_start(
        self,
        index: int | None,
        kind: str,
        what: str,
        repeat: float,
        time_ns: int,
        rows: ProtocolRows,
        texts: _Texts,
    ) -> None:
        self._carry.wait_from_ns = time_ns
        if kind in CLEAR_FORCES_AT:
            rows.clear_forces.append(time_ns)
        if kind in CLEAR_TARGET_AT:
            rows.targets.append((time_ns, None))
        rows.lane(paths.STEP_LANE, time_ns, what)
        state = f"repeat {int(repeat) + 1}" if math.isfinite(repeat) else ""
        if state != self._carry.repeat:
            rows.lane(paths.REPEAT_LANE, time_ns, state)
            self._carry.repeat = state
        texts.add(paths.LOG_PROTOCOL, time_ns, "INFO", f"> step {index} {what}")
        if index is not None and (target := self.context.targets.get(index)) is not None:
            rows.target(time_ns, target)

    def _events(self, columns: Columns, texts: _Texts) -> None:
        levels, sources, messages = (
            columns.text("level"),
            columns.text("source"),
            columns.text("message"),
        )
        for row, time_ns in enumerate(columns.times_ns.tolist()):
            level = _LEVELS.get((levels[row] or "info").lower(), "INFO")
            texts.add(paths.LOG_EVENTS, time_ns, level, f"{sources[row] or '?'}: {messages[row]}")

    def _lifecycle(self, columns: Columns, texts: _Texts) -> None:
        event, protocol, rig = columns.text("event"), columns.text("protocol"), columns.text("rig")
        simulated, outcome, reason = (
            columns.flag("simulated"),
            columns.text("outcome"),
            columns.text("reason"),
        )
        for row, time_ns in enumerate(columns.times_ns.tolist()):
            if event[row] == "started":
                text = started_text(protocol[row], rig[row], simulated[row])
                texts.add(paths.LOG_RUN, time_ns, "INFO", text)
            else:
                level, text = ended_text(outcome[row], reason[row])
                texts.add(paths.LOG_RUN, time_ns, level, text)

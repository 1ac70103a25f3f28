"""Measured against predicted, from one log: per repeat, per configuration, across them.

For every ``sample_scale`` step of the plan that ended well, the measured force is the mean of
the scale samples the step kept (inside its start and end events; only stable ones when the
step waited for stable readings), and the prediction is F = J^-T(q) tau recomputed from the
motor states reported inside the same window. Per configuration the repeat means are summarised
(mean, sd, n, Student-t 95 % interval) and judged against the protocol's tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from benchrig.record import schemas
from benchrig.report.predict import Prediction, pair_states, predict, states_at
from benchrig.report.results import (
    ConfigurationResult,
    CrossCheck,
    Outcome,
    Pose,
    RatioRow,
    RepeatResult,
    RepeatTrace,
    RunReport,
    Window,
)
from benchrig.report.source import MOTORS, ConfigurationPlan, RunSource, StepPlan
from benchrig.report.stats import Ratio, Summary, ratio, summarise
from benchrig.report.verdict import Tolerance, Verdict

#: The recomputed and the live prediction agree within max(this, CROSS_CHECK_REL x |live|).
CROSS_CHECK_ABS_N = 0.05
CROSS_CHECK_REL = 0.005
#: Longest series drawn per motor and repeat (decimated by a fixed stride beyond).
TRACE_POINTS_MAX = 500


@dataclass
class _Tables:
    """The topics the analysis reads (motor states always present, maybe empty)."""

    motors: dict[str, pd.DataFrame]
    commands: dict[str, pd.DataFrame | None]
    scale: pd.DataFrame | None
    live: pd.DataFrame | None

    @property
    def has_motors(self) -> bool:
        return all(len(frame) for frame in self.motors.values())


_EMPTY_STATES = pd.DataFrame(
    {
        "log_time_ns": np.empty(0, dtype=np.int64),
        "position_rad": np.empty(0),
        "current_a": np.empty(0),
    }
)


def _tables(source: RunSource) -> _Tables:
    motors = {}
    for motor in MOTORS:
        frame = source.table(schemas.motor_state_topic(motor))
        motors[motor] = frame if frame is not None else _EMPTY_STATES
    commands = {m: source.table(schemas.motor_command_topic(m)) for m in MOTORS}
    return _Tables(
        motors, commands, source.table(schemas.SCALE_SAMPLE), source.table(schemas.MODEL_PREDICTION)
    )


def _window_samples(
    tables: _Tables, start_ns: int, end_ns: int, stable_only: bool
) -> tuple[tuple[int, ...], tuple[float, ...]]:
    scale = tables.scale
    if scale is None or scale.empty:
        return (), ()
    times = scale["log_time_ns"].to_numpy(dtype=np.int64)
    lo = int(np.searchsorted(times, start_ns, side="left"))
    hi = int(np.searchsorted(times, end_ns, side="right"))
    force = scale["force_n"].to_numpy(dtype=np.float64, na_value=np.nan)[lo:hi]
    keep = np.isfinite(force)
    if stable_only and "stable" in scale:
        keep &= scale["stable"].to_numpy(dtype=bool, na_value=False)[lo:hi]
    return tuple(int(t) for t in times[lo:hi][keep]), tuple(float(f) for f in force[keep])


def _mean(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(math.fsum(finite.tolist()) / len(finite)) if len(finite) else None


def _latest_before(
    steps: Sequence[StepPlan], index: int, kinds: tuple[str, ...]
) -> StepPlan | None:
    found = None
    for step in steps:
        if step.index >= index:
            break
        if step.kind in kinds:
            found = step
    return found


def _pose_of(step: StepPlan | None) -> Pose | None:
    if step is None:
        return None
    raw = step.params.get("pose") if step.kind == "pose" else step.params.get("start_pose")
    if not isinstance(raw, dict):
        return None
    try:
        foot = raw["foot_m"]
        return Pose(
            foot_m=(float(foot[0]), float(foot[1])),
            mode=str(raw.get("mode", "-+")),
            branch=str(raw.get("branch", "down")),
            q_rad={k: float(v) for k, v in raw.get("q_rad", {}).items()},
            condition_number=_float_or_none(raw.get("condition_number")),
            max_fx_per_nm=_float_or_none(raw.get("max_fx_per_nm")),
        )
    except (KeyError, TypeError, ValueError, IndexError):
        return None


def _float_or_none(value: object) -> float | None:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


@dataclass
class _Repeat:
    """A repeat's result with the live and recomputed predictions at its samples."""

    result: RepeatResult
    live_t_ns: np.ndarray
    live_n: np.ndarray
    recomputed_n: np.ndarray


class _RunAnalyser:
    """Works through one log's configurations and repeats."""

    def __init__(self, source: RunSource) -> None:
        self.source = source
        self.tables = _tables(source)
        self.by_config: dict[str, list[StepPlan]] = {}
        for step in source.steps:
            self.by_config.setdefault(step.configuration, []).append(step)

    # -- one repeat --------------------------------------------------------------------------

    def _live(self, config: str, start_ns: int, end_ns: int) -> tuple[np.ndarray, np.ndarray]:
        live = self.tables.live
        if live is None or live.empty:
            return np.empty(0, dtype=np.int64), np.empty(0)
        times = live["log_time_ns"].to_numpy(dtype=np.int64)
        mask = (times >= start_ns) & (times <= end_ns)
        if "configuration" in live:
            mask &= (live["configuration"].astype(object) == config).to_numpy(dtype=bool)
        values = live["scale_force_n"].to_numpy(dtype=np.float64, na_value=np.nan)
        return times[mask], values[mask]

    def repeat(self, plan: ConfigurationPlan, repeat: int | None, steps: list[StepPlan]) -> _Repeat:
        events = self.source.events
        config_steps = self.by_config.get(plan.name, [])
        complete = all(events.get(s.index) is not None and events[s.index].ok for s in steps)
        windows: list[Window] = []
        predictions: list[Prediction] = []
        model_only: list[tuple[float, float]] = []
        live_t: list[np.ndarray] = []
        live_v: list[np.ndarray] = []
        branch = "down"
        for step in steps:
            if step.kind != "sample_scale":
                continue
            event = events.get(step.index)
            if event is None or not event.ok or event.start_ns is None or event.end_ns is None:
                continue
            times, samples = _window_samples(
                self.tables, event.start_ns, event.end_ns, bool(step.params.get("wait_stable"))
            )
            windows.append(Window(step.index, event.start_ns, event.end_ns, times, samples))
            pose = _pose_of(_latest_before(config_steps, step.index, ("pose", "follow_path")))
            branch = pose.branch if pose else "down"
            if self.tables.has_motors:
                states = pair_states(self.tables.motors, event.start_ns, event.end_ns)
                predictions.append(predict(plan.lengths, self.source.model, states, branch))
            ramp = _latest_before(config_steps, step.index, ("ramp_current",))
            if ramp is not None and "predicted_scale_n" in ramp.params:
                model_only.append(
                    (float(ramp.params["predicted_scale_n"]), float(ramp.params["predicted_fx_n"]))
                )
            t, v = self._live(plan.name, event.start_ns, event.end_ns)
            live_t.append(t)
            live_v.append(v)
        kept = np.array([v for w in windows for v in w.samples_n])
        joined = (
            {
                key: np.concatenate([getattr(p, key) for p in predictions])
                for key in ("scale_n", "fx_n", "fy_n")
            }
            if predictions
            else {key: np.empty(0) for key in ("scale_n", "fx_n", "fy_n")}
        )
        q_mean = None
        if predictions and sum(len(p.fx_n) for p in predictions):
            q_mean = {
                m: float(np.mean(np.concatenate([p.q_rad[m] for p in predictions]))) for m in MOTORS
            }
        live_times = np.concatenate(live_t) if live_t else np.empty(0, dtype=np.int64)
        live_values = np.concatenate(live_v) if live_v else np.empty(0)
        recomputed = np.empty(0)
        if len(live_times) and self.tables.has_motors:
            at = states_at(self.tables.motors, live_times)
            recomputed = predict(plan.lengths, self.source.model, at, branch).scale_n
        result = RepeatResult(
            configuration=plan.name,
            repeat=repeat,
            complete=complete,
            windows=tuple(windows),
            measured_n=_mean(kept),
            predicted_scale_n=_mean(joined["scale_n"]),
            predicted_fx_n=_mean(joined["fx_n"]),
            predicted_fy_n=_mean(joined["fy_n"]),
            model_only_scale_n=_mean(np.array([m[0] for m in model_only])),
            model_only_fx_n=_mean(np.array([m[1] for m in model_only])),
            live_scale_n=_mean(live_values),
            motor_states=len(joined["scale_n"]),
            q_rad=q_mean,
        )
        return _Repeat(result, live_times, live_values, recomputed)

    # -- one configuration -------------------------------------------------------------------

    def configuration(self, plan: ConfigurationPlan) -> tuple[ConfigurationResult, list[_Repeat]]:
        source = self.source
        steps = self.by_config.get(plan.name, [])
        groups: dict[int | None, list[StepPlan]] = {}
        for step in steps:
            if step.repeat is not None or step.kind == "sample_scale":
                groups.setdefault(step.repeat, []).append(step)
        repeats = [self.repeat(plan, r, group) for r, group in groups.items()]
        measured = summarise(
            [r.result.measured_n for r in repeats if r.result.measured_n is not None]
        )
        judged = [r.result for r in repeats if r.result.measured_n is not None]
        predicted = summarise(
            [r.predicted_scale_n for r in judged if r.predicted_scale_n is not None]
        )
        events = [source.events.get(s.index) for s in steps]
        started = any(e is not None and e.start_ns is not None for e in events)
        finished = bool(steps) and all(e is not None and e.ok for e in events)
        starts = [e.start_ns for e in events if e is not None and e.start_ns is not None]
        ends = [e.end_ns for e in events if e is not None and e.end_ns is not None]
        tolerance = Tolerance(plan.tolerance_abs_n, plan.tolerance_rel, source.marginal_band)
        cross = _cross_check(repeats)
        windows = [s for s in steps if s.kind == "sample_scale"]
        pose_step = _latest_before(
            steps, windows[0].index if windows else 1 << 62, ("pose", "follow_path")
        )
        verdict, reason = self._verdict(
            plan, started, finished, measured, predicted, len(repeats), repeats
        )
        prediction = predicted.mean
        limit = tolerance.limit_n(prediction) if prediction is not None else None
        difference = (
            measured.mean - prediction
            if measured.mean is not None and prediction is not None
            else None
        )
        relative = difference / abs(prediction) if difference is not None and prediction else None
        result = ConfigurationResult(
            name=plan.name,
            preset=plan.preset,
            lengths=plan.lengths,
            tolerance=tolerance,
            verdict=verdict,
            reason=reason,
            expectation=(
                tolerance.expectation_text(prediction)
                if prediction is not None
                else tolerance.rule_text()
            ),
            finding=_finding(verdict, reason, measured, difference, relative),
            measured=measured,
            predicted=predicted,
            predicted_fx_n=_mean_of([r.predicted_fx_n for r in judged]),
            model_only_n=_mean_of([r.model_only_scale_n for r in judged]),
            live_n=_mean_of([r.live_scale_n for r in judged]),
            difference_n=difference,
            relative_error=relative,
            limit_n=limit,
            published_force_n=plan.published_force_n,
            published_uncertainty_n=plan.published_uncertainty_n,
            repeats=tuple(r.result for r in repeats),
            planned_repeats=len(repeats),
            cross_check=cross,
            pose=_pose_of(pose_step),
            duration_s=(max(ends) - min(starts)) / 1e9 if starts and ends else 0.0,
            start_ns=min(starts) if starts else None,
        )
        return result, repeats

    def _verdict(
        self,
        plan: ConfigurationPlan,
        started: bool,
        finished: bool,
        measured: Summary,
        predicted: Summary,
        planned: int,
        repeats: list[_Repeat],
    ) -> tuple[Verdict, str]:
        run = self.source.lifecycle
        ended = (
            f"the run {run.outcome}"
            if run.outcome
            else "the log ends without the end of the run (cut short?)"
        )
        if not finished:
            done = sum(1 for r in repeats if r.result.complete)
            if run.outcome == "completed" and started:
                return Verdict.ABORTED, (
                    f"the log does not show this configuration finishing ({done} of {planned} "
                    "repeats complete)"
                )
            if started:
                return Verdict.ABORTED, (
                    f"{ended} before this configuration finished ({done} of {planned} repeats "
                    "complete)"
                )
            return Verdict.SKIPPED, f"not reached: {ended} before it started"
        if measured.n == 0:
            return Verdict.SKIPPED, "no scale samples: the protocol samples nothing here"
        if predicted.mean is None:
            return Verdict.FAIL, "no prediction: no motor states were reported in the windows"
        assert measured.mean is not None
        tolerance = Tolerance(plan.tolerance_abs_n, plan.tolerance_rel, self.source.marginal_band)
        return tolerance.judge(measured.mean, predicted.mean), ""

    # -- traces ------------------------------------------------------------------------------

    def trace(self, plan: ConfigurationPlan, repeat: _Repeat) -> RepeatTrace | None:
        """The repeat's series for its plot, or None if it never started."""
        steps = [
            s
            for s in self.by_config.get(plan.name, [])
            if s.repeat == repeat.result.repeat
            and (s.repeat is not None or s.kind == "sample_scale")
        ]
        events = [self.source.events.get(s.index) for s in steps]
        starts = [e.start_ns for e in events if e is not None and e.start_ns is not None]
        if not starts:
            return None
        t0 = min(starts)
        ends = [e.end_ns for e in events if e is not None and e.end_ns is not None]
        t1 = max([*ends, t0])
        if not all(e is not None and e.end_ns is not None for e in events):
            t1 = max(t1, self.source.end_ns or t1)
        motor_t, current = {}, {}
        for motor, frame in self.tables.motors.items():
            t, v = _slice(frame, "current_a", t0, t1)
            motor_t[motor], current[motor] = (t - t0) / 1e9, v
        command_t, command = {}, {}
        for motor, frame in self.tables.commands.items():
            if frame is None or "current_a" not in frame:
                command_t[motor], command[motor] = np.empty(0), np.empty(0)
                continue
            t, v = _slice(frame, "current_a", t0, t1)
            keep = np.isfinite(v)
            command_t[motor], command[motor] = (t[keep] - t0) / 1e9, v[keep]
        scale_t, scale_v = (
            _slice(self.tables.scale, "force_n", t0, t1, decimate=False)
            if self.tables.scale is not None
            else (np.empty(0, dtype=np.int64), np.empty(0))
        )
        windows = repeat.result.windows
        kept_t = np.array([t for w in windows for t in w.sample_times_ns], dtype=np.int64)
        kept_v = np.array([v for w in windows for v in w.samples_n])
        return RepeatTrace(
            configuration=plan.name,
            repeat=repeat.result.repeat,
            t0_ns=t0,
            motor_t_s=motor_t,
            current_a=current,
            command_t_s=command_t,
            command_current_a=command,
            scale_t_s=(scale_t - t0) / 1e9,
            scale_n=scale_v,
            kept_t_s=(kept_t - t0) / 1e9,
            kept_n=kept_v,
            windows_s=tuple(((w.start_ns - t0) / 1e9, (w.end_ns - t0) / 1e9) for w in windows),
            predicted_scale_n=repeat.result.predicted_scale_n,
        )


def _slice(
    frame: pd.DataFrame, column: str, t0: int, t1: int, decimate: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    times = frame["log_time_ns"].to_numpy(dtype=np.int64)
    lo = int(np.searchsorted(times, t0, side="left"))
    hi = int(np.searchsorted(times, t1, side="right"))
    values = frame[column].to_numpy(dtype=np.float64, na_value=np.nan)[lo:hi]
    times = times[lo:hi]
    if decimate and len(times) > TRACE_POINTS_MAX:
        stride = math.ceil(len(times) / TRACE_POINTS_MAX)
        times, values = times[::stride], values[::stride]
    return times, values


def _mean_of(values: Sequence[float | None]) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return math.fsum(finite) / len(finite) if finite else None


def _cross_check(repeats: list[_Repeat]) -> CrossCheck:
    live = np.concatenate([r.live_n for r in repeats]) if repeats else np.empty(0)
    recomputed = np.concatenate([r.recomputed_n for r in repeats]) if repeats else np.empty(0)
    if len(live) == 0 or len(recomputed) != len(live):
        return CrossCheck(0, None, CROSS_CHECK_ABS_N)
    diff = np.abs(recomputed - live)
    finite = diff[np.isfinite(diff)]
    limit = max(CROSS_CHECK_ABS_N, CROSS_CHECK_REL * float(np.nanmax(np.abs(live))))
    worst = float(finite.max()) if len(finite) == len(diff) else math.inf
    return CrossCheck(len(live), worst, limit)


def _finding(
    verdict: Verdict,
    reason: str,
    measured: Summary,
    difference: float | None,
    relative: float | None,
) -> str:
    if measured.mean is None:
        return reason or "no samples"
    if measured.half_width is not None:
        text = (
            f"measured {measured.mean:.1f} ± {measured.half_width:.1f} N "
            f"(95 % CI, n = {measured.n})"
        )
    else:
        text = f"measured {measured.mean:.1f} N (n = {measured.n}, no interval from one repeat)"
    if difference is not None:
        text += f", {difference:+.1f} N"
        if relative is not None:
            text += f" ({relative * 100:+.1f} %)"
        text += " from the prediction"
    if verdict in (Verdict.ABORTED, Verdict.SKIPPED) or reason:
        text += f"; {verdict.value}: {reason}"
    return text


def _ratios(
    configs: Sequence[ConfigurationResult], baseline: ConfigurationResult
) -> list[RatioRow]:
    base = baseline
    rows = []
    for config in configs:
        if config is base:
            one = Ratio(1.0, 0.0)
            rows.append(
                RatioRow(
                    config.name,
                    one if config.measured.mean else Ratio(None, None),
                    one if config.predicted.mean else Ratio(None, None),
                    one if config.model_only_n else Ratio(None, None),
                    one if config.published_force_n else Ratio(None, None),
                    config.published_force_n,
                    config.published_uncertainty_n,
                )
            )
            continue
        rows.append(
            RatioRow(
                configuration=config.name,
                measured=ratio(
                    config.measured.mean, base.measured.mean, config.measured.sem, base.measured.sem
                ),
                predicted=ratio(
                    config.predicted.mean,
                    base.predicted.mean,
                    config.predicted.sem,
                    base.predicted.sem,
                ),
                model_only=ratio(config.model_only_n, base.model_only_n),
                published=ratio(
                    config.published_force_n,
                    base.published_force_n,
                    config.published_uncertainty_n,
                    base.published_uncertainty_n,
                ),
                published_force_n=config.published_force_n,
                published_uncertainty_n=config.published_uncertainty_n,
            )
        )
    return rows


def _run_outcome(source: RunSource) -> tuple[str, str]:
    life = source.lifecycle
    if life.outcome:
        return life.outcome, life.reason or ""
    return "unknown", "the log ends without the end of the run (cut short?)"


def analyse_run(source: RunSource, label: str | None = None) -> RunReport:
    """The report of one run log: every configuration judged, ratios, warnings, plot series."""
    analyser = _RunAnalyser(source)
    configs: list[ConfigurationResult] = []
    traces: list[RepeatTrace] = []
    warnings: list[str] = []
    for plan in source.configurations:
        result, repeats = analyser.configuration(plan)
        configs.append(result)
        for repeat in repeats:
            trace = analyser.trace(plan, repeat)
            if trace is not None:
                traces.append(trace)
        warnings.extend(_config_warnings(source, result))
    baseline = next((c for c in configs if c.name == "baseline"), configs[0] if configs else None)
    run_outcome, run_reason = _run_outcome(source)
    if any(c.verdict is Verdict.FAIL for c in configs):
        outcome = Outcome.FAIL
    elif run_outcome != "completed":
        outcome = Outcome.ABORTED
    else:
        outcome = Outcome.PASS
    if (
        run_outcome == "completed"
        and configs
        and all(c.verdict is Verdict.SKIPPED for c in configs)
    ):
        warnings.append("no expectation was judged: no configuration has scale samples")
    return RunReport(
        label=label or source.path.name,
        log_name=source.path.name,
        sha256=source.sha256,
        size_bytes=source.size_bytes,
        protocol=source.protocol,
        rig=source.rig,
        simulated=source.simulated,
        software_version=source.software_version,
        git_describe=source.git_describe,
        start_ns=source.start_ns,
        end_ns=source.end_ns,
        run_outcome=run_outcome,
        run_reason=run_reason,
        outcome=outcome,
        marginal_band=source.marginal_band,
        scale_sign=source.model.scale_sign,
        baseline=baseline.name if baseline else None,
        configurations=tuple(configs),
        ratios=tuple(_ratios(configs, baseline)) if baseline else (),
        warnings=tuple(warnings),
        integrity=tuple(source.integrity),
        traces=tuple(traces),
    )


def _config_warnings(source: RunSource, result: ConfigurationResult) -> list[str]:
    out = []
    if result.cross_check.agrees is False:
        out.append(
            f"{result.name}: the prediction recomputed from the motor states differs from the "
            f"log's /model/prediction by up to {result.cross_check.max_abs_difference_n:.3f} N "
            f"(limit {result.cross_check.limit_n:.3f} N): check the calibration and torque "
            "constants in the log"
        )
    steps = {s.index: s for s in source.steps}
    for repeat in result.repeats:
        for window in repeat.windows:
            wanted = steps[window.step_index].params.get("samples")
            if isinstance(wanted, int) and len(window.samples_n) < wanted:
                out.append(
                    f"{result.name} repeat {_repeat_text(repeat.repeat)}: the sampled window holds "
                    f"{len(window.samples_n)} of {wanted} planned samples"
                )
    return out


def _repeat_text(repeat: int | None) -> str:
    return "-" if repeat is None else str(repeat + 1)

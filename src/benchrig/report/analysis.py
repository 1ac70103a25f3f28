"""Measured against predicted, from one log: per repeat, per configuration, across them.

For every ``sample_scale`` step of the plan that ended well, the measured force is the mean of
the scale samples the step kept (inside its start and end events; only stable ones when the
step waited for stable readings), and the prediction is F = J^-T(q) tau recomputed from the
motor states reported inside the same window (a typed reading has a window of its own:
``benchrig.report.gather.step_windows``). Per configuration the repeat means are summarised
(mean, sd, n, Student-t 95 % interval) and judged against the protocol's tolerance.

Both sides carry an uncertainty (``benchrig.report.uncertainty``): the prediction's propagated
through the model from the same motor states with the rig's budget in the plan, the measurement's
from the repeat scatter and the scale. A configuration is judged on its normalised error E_n or
its tolerance, as the protocol says.

Three stages: gather (``benchrig.report.gather``: what the log holds in each window), summarise
(repeats into a configuration), judge (``benchrig.report.judge``: verdicts and their words).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from benchrig.model import ConfigurationState, Propagated, normalised_error
from benchrig.model.kinematics import AssemblyBranch
from benchrig.plan import (
    MOTORS,
    FollowPathStep,
    PlannedConfiguration,
    PlannedPose,
    PlanStep,
    PlanSupply,
    PoseStep,
    RampCurrentStep,
    SampleScaleStep,
    sensitivity_warnings,
)
from benchrig.report.checks import Check, worst
from benchrig.report.gather import (
    Span,
    Tables,
    latest_before,
    live_predictions,
    read_tables,
    repeat_groups,
    span,
    step_windows,
    window_samples,
)
from benchrig.report.judge import (
    Rule,
    config_warnings,
    cross_check,
    finding,
    force_check,
    ratios,
    run_outcome,
    verdict,
)
from benchrig.report.ordering import ordering
from benchrig.report.predict import (
    MotorSamples,
    Prediction,
    largest,
    largest_at,
    pair_states,
    predict,
    states_at,
)
from benchrig.report.results import (
    Comparison,
    ConfigurationResult,
    CrossCheck,
    Outcome,
    RepeatResult,
    RepeatTrace,
    RunReport,
    Window,
)
from benchrig.report.rig_calibration import rig_calibration
from benchrig.report.source import RunSource
from benchrig.report.stats import Summary, summarise
from benchrig.report.supply import TorqueBound, torque_bound
from benchrig.report.traces import repeat_trace
from benchrig.report.uncertainty import (
    configuration_state,
    measured_uncertainty,
    other_end_state,
    prediction_uncertainty,
    ratios_of,
    states_max,
)
from benchrig.report.verdict import NormalisedErrorRule, Tolerance, Verdict
from benchrig.report.walk_gather import WalkSeries, walk_series
from benchrig.report.walking import WalkContext, walking_checks

#: The steps whose planned pose a later sample is taken at.
POSING: tuple[type[PlanStep], ...] = (PoseStep, FollowPathStep)


@dataclass
class Repeat:
    """A repeat's result with its steps and the live and recomputed predictions at its samples."""

    result: RepeatResult
    steps: list[PlanStep]
    live_t_ns: np.ndarray
    live_n: np.ndarray
    recomputed_n: np.ndarray
    states: tuple[MotorSamples, ...] = ()  # the motor states of its sampled windows


@dataclass(frozen=True)
class _WindowEvidence:
    """What one good ``sample_scale`` window holds."""

    window: Window
    branch: AssemblyBranch
    prediction: Prediction | None  # None: the log has no motor states
    model_only: tuple[float, float] | None  # (scale, F_x) of the ramp before it, planned
    live_t_ns: np.ndarray
    live_n: np.ndarray
    states: MotorSamples | None = None
    commanded_a: dict[str, float] | None = None  # motor currents of the ramp before it


def _mean(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(math.fsum(finite.tolist()) / len(finite)) if len(finite) else None


def _mean_of(values: Sequence[float | None]) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return math.fsum(finite) / len(finite) if finite else None


def _concatenate(parts: Sequence[np.ndarray], dtype: type = np.float64) -> np.ndarray:
    return np.concatenate(parts) if parts else np.empty(0, dtype=dtype)


class _RunAnalyser:
    """Works through one log's configurations and repeats."""

    def __init__(self, source: RunSource, leg: str = "") -> None:
        self.source = source
        self.leg = leg
        self.tables: Tables = read_tables(source, leg)
        #: per configuration: its reported states and its planned state at the other end
        self.states: dict[str, tuple[ConfigurationState | None, ConfigurationState | None]] = {}
        self.by_config: dict[str, list[PlanStep]] = {}
        for step in source.steps:
            self.by_config.setdefault(step.configuration, []).append(step)

    # -- gather: one window ------------------------------------------------------------------

    def _windows(
        self, config: PlannedConfiguration, step: SampleScaleStep
    ) -> tuple[list[_WindowEvidence], int]:
        """The evidence of one ``sample_scale`` step's windows, if it ended well, and how many
        of its readings are missing."""
        found = step_windows(self.tables, self.source.steps, self.source.events, step)
        if found is None:
            return [], 0
        config_steps = self.by_config.get(config.name, [])
        pose = _pose_before(config_steps, step.index)
        branch: AssemblyBranch = pose.branch if pose else "down"
        ramp = _ramp_before(config_steps, step.index)
        model_only = (ramp.params.predicted_scale_n, ramp.params.predicted_fx_n) if ramp else None
        commanded = dict(ramp.params.motor_current_a) if ramp else None
        evidence = []
        for w in found.windows:
            times, samples = window_samples(
                self.tables, w.samples_from_ns, w.samples_to_ns, step.params.wait_stable
            )
            prediction = states = None
            if self.tables.has_motors:
                states = pair_states(self.tables.motors, w.start_ns, w.end_ns)
                prediction = self._predict(config, states, branch, with_friction=True)
                if w.peak:
                    states = _at_largest(states, prediction)
                    prediction = largest(prediction)
            live_t, live_v = live_predictions(
                self.tables, config.name, w.samples_from_ns, w.samples_to_ns
            )
            window = Window(step.index, w.start_ns, w.end_ns, times, samples)
            evidence.append(
                _WindowEvidence(
                    window, branch, prediction, model_only, live_t, live_v, states, commanded
                )
            )
        return evidence, found.missing

    def _predict(
        self,
        config: PlannedConfiguration,
        states: MotorSamples,
        branch: AssemblyBranch,
        with_friction: bool = False,
    ) -> Prediction:
        """F = J^-T(q) tau from the states; ``with_friction``: less the rig's stated joint
        friction (the judged prediction; the live prediction it is cross-checked with has
        none)."""
        source = self.source
        friction = source.plan.uncertainty.friction_nm if with_friction else None
        return predict(config.lengths, source.motors, source.scale_sign, states, branch, friction)

    # -- summarise: one repeat ---------------------------------------------------------------

    def repeat(
        self, config: PlannedConfiguration, repeat: int | None, steps: list[PlanStep]
    ) -> Repeat:
        """One repeat's windows gathered and summarised."""
        found = [self._windows(config, s) for s in steps if isinstance(s, SampleScaleStep)]
        evidence = _RepeatEvidence.join([e for windows, _ in found for e in windows])
        recomputed = np.empty(0)
        if len(evidence.live_t_ns) and self.tables.has_motors:
            at = states_at(self.tables.motors, evidence.live_t_ns)
            recomputed = self._predict(config, at, evidence.branch).scale_n
        complete = span(steps, self.source.events).ok
        result = evidence.result(
            config.name, repeat, complete, self.source.plan.supply, sum(m for _, m in found)
        )
        return Repeat(
            result, steps, evidence.live_t_ns, evidence.live_n, recomputed, evidence.states
        )

    # -- summarise and judge: one configuration ----------------------------------------------

    def configuration(
        self, config: PlannedConfiguration
    ) -> tuple[ConfigurationResult, list[Repeat]]:
        """The configuration's repeats, summarised and judged."""
        source = self.source
        steps = self.by_config.get(config.name, [])
        repeats = [self.repeat(config, r, group) for r, group in repeat_groups(steps).items()]
        summary = _Summaries.of(repeats)
        ran = span(steps, source.events)
        tolerance = Tolerance(config.tolerance_abs_n, config.tolerance_rel, source.marginal_band)
        rule: Rule = tolerance
        if config.criterion == "en":
            rule = NormalisedErrorRule(source.marginal_band, source.plan.uncertainty.k)
        comparison = self._comparison(config, steps, repeats, summary)
        judgement, reason = verdict(
            rule,
            source.lifecycle.outcome,
            started=ran.started,
            finished=bool(steps) and ran.ok,
            measured=summary.measured,
            predicted=summary.predicted,
            repeats=(sum(1 for r in repeats if r.result.complete), len(repeats)),
            en=comparison.en,
        )
        difference, relative = _difference(summary.measured, summary.predicted)
        result = ConfigurationResult(
            name=config.name,
            preset=config.preset,
            lengths=config.lengths,
            tolerance=tolerance,
            verdict=judgement,
            reason=reason,
            expectation=_expectation(rule, summary.predicted, comparison),
            finding=finding(
                judgement, reason, summary.measured, difference, relative, comparison.en
            ),
            measured=summary.measured,
            predicted=summary.predicted,
            predicted_fx_n=summary.mean_of("predicted_fx_n"),
            model_only_n=summary.mean_of("model_only_scale_n"),
            live_n=summary.mean_of("live_scale_n"),
            difference_n=difference,
            relative_error=relative,
            limit_n=_limit(tolerance, summary.predicted),
            published_force_n=config.published_force_n,
            published_uncertainty_n=config.published_uncertainty_n,
            repeats=tuple(r.result for r in repeats),
            planned_repeats=len(repeats),
            cross_check=_cross_check(repeats),
            pose=_planned_pose(steps),
            duration_s=ran.duration_s,
            start_ns=ran.first_start_ns,
            criterion=config.criterion,
            rule=rule,
            comparison=comparison,
        )
        return self._judged(config, steps, ran, result), repeats

    # -- walks and every check of a configuration -------------------------------------------------

    def _walks(self, config: PlannedConfiguration, steps: Sequence[PlanStep]) -> list[WalkSeries]:
        """The evidence of each walk of the configuration that started."""
        out = []
        for step in steps:
            event = self.source.events.get(step.index)
            if not isinstance(step, FollowPathStep) or event is None or event.start_ns is None:
                continue
            end = event.end_ns or self.source.end_ns or event.start_ns
            found = walk_series(
                self.source, self.tables, config.lengths, step, (event.start_ns, end), self.leg
            )
            if found is not None:
                out.append(found)
        return out

    def _judged(
        self,
        config: PlannedConfiguration,
        steps: Sequence[PlanStep],
        ran: Span,
        result: ConfigurationResult,
    ) -> ConfigurationResult:
        """The configuration with its checks: the pull test's where it samples the scale, the
        walking checks where the plan asks for them; its verdict the worst of them."""
        checks: list[Check] = []
        if any(isinstance(s, SampleScaleStep) for s in steps):
            checks.append(force_check(result))
        walks = self._walks(config, steps)
        finished = bool(steps) and ran.ok
        ctx = WalkContext(
            motors=tuple(MOTORS) if self.leg else tuple(self.source.motors),
            marginal_band=self.source.marginal_band,
            walked=any(isinstance(s, FollowPathStep) for s in steps),
            finished=finished,
            why_unfinished="" if finished else _why_unfinished(self.source, ran),
        )
        walking = walking_checks(walks, config.walking, ctx)
        if not walking:
            return replace(result, checks=tuple(checks))
        if not checks:  # walks only: the configuration's words are its checks' tally
            result = replace(
                result,
                reason="",
                expectation=f"walking: {len(walking)} checks",
                finding=_tally(walking),
            )
        checks += walking
        judgement = worst(c.verdict for c in checks)
        return replace(result, verdict=judgement, checks=tuple(checks), walks=tuple(walks))

    # -- the two uncertainties ---------------------------------------------------------------

    def _comparison(
        self,
        config: PlannedConfiguration,
        steps: list[PlanStep],
        repeats: Sequence[Repeat],
        summary: _Summaries,
    ) -> Comparison:
        """u_p from the judged repeats' motor states, u_m from their means, and E_n; the
        planned prediction at the stance's other end (kept for the ratios)."""
        source, budget = self.source, self.source.plan.uncertainty
        judged = [r for r in repeats if r.result.measured_n is not None]
        pose = _planned_pose(steps)
        state = configuration_state(
            config.name,
            config.lengths,
            source.motors,
            source.scale_sign,
            pose.branch if pose else "down",
            [s for r in judged for s in r.states],
            states_max(budget),
        )
        other = other_end_state(
            config.name, config.lengths, pose, _ramps(steps), source.motors, source.scale_sign
        )
        self.states[config.name] = (state, other)
        prediction = prediction_uncertainty(state, budget) if state is not None else None
        other_end = prediction_uncertainty(other, budget) if other is not None else None
        measured = measured_uncertainty(
            [r.result.measured_n for r in judged if r.result.measured_n is not None], budget
        )
        en = None
        if prediction is not None and measured is not None and summary.predicted.mean is not None:
            en = normalised_error(
                measured.value_n, measured.U_n, summary.predicted.mean, prediction.U_n
            )
        return Comparison(prediction, measured, en, other_end)

    def ratio_predictions(
        self, baseline: str
    ) -> tuple[dict[str, Propagated], dict[str, Propagated]]:
        """The predicted ratios to the baseline with their jointly propagated uncertainties, at
        the chosen end (from the motor states) and at the other end (planned)."""
        budget = self.source.plan.uncertainty
        chosen = [s for s, _ in self.states.values() if s is not None]
        other = [o for _, o in self.states.values() if o is not None]
        return ratios_of(chosen, baseline, budget), ratios_of(other, baseline, budget)


@dataclass(frozen=True)
class _Summaries:
    """The repeats of a configuration that measured something, and their statistics."""

    judged: tuple[RepeatResult, ...]
    measured: Summary  # of the repeat means of the scale
    predicted: Summary  # of the repeat means of the recomputed prediction

    @classmethod
    def of(cls, repeats: Sequence[Repeat]) -> _Summaries:
        """Summaries over the repeats with a measured mean."""
        judged = tuple(r.result for r in repeats if r.result.measured_n is not None)
        return cls(
            judged,
            summarise([r.measured_n for r in judged if r.measured_n is not None]),
            summarise([r.predicted_scale_n for r in judged if r.predicted_scale_n is not None]),
        )

    def mean_of(self, name: str) -> float | None:
        """The mean over the judged repeats of one of their fields (finite values only)."""
        return _mean_of([getattr(r, name) for r in self.judged])


def _limit(tolerance: Tolerance, predicted: Summary) -> float | None:
    return tolerance.limit_n(predicted.mean) if predicted.mean is not None else None


def _cross_check(repeats: Sequence[Repeat]) -> CrossCheck:
    return cross_check(
        _concatenate([r.live_n for r in repeats]), _concatenate([r.recomputed_n for r in repeats])
    )


@dataclass(frozen=True)
class _RepeatEvidence:
    """The good windows of one repeat, joined."""

    windows: tuple[Window, ...]
    predictions: tuple[Prediction, ...]
    model_only: tuple[tuple[float, float], ...]
    live_t_ns: np.ndarray
    live_n: np.ndarray
    branch: AssemblyBranch  # of the last window (the pose its live predictions are at)
    states: tuple[MotorSamples, ...]
    commanded_a: dict[str, float] | None  # of the last window's ramp

    @classmethod
    def join(cls, evidence: Sequence[_WindowEvidence]) -> _RepeatEvidence:
        """The windows' evidence together, in order."""
        return cls(
            windows=tuple(e.window for e in evidence),
            predictions=tuple(e.prediction for e in evidence if e.prediction is not None),
            model_only=tuple(e.model_only for e in evidence if e.model_only is not None),
            live_t_ns=_concatenate([e.live_t_ns for e in evidence], np.int64),
            live_n=_concatenate([e.live_n for e in evidence]),
            branch=evidence[-1].branch if evidence else "down",
            states=tuple(e.states for e in evidence if e.states is not None and len(e.states)),
            commanded_a=evidence[-1].commanded_a if evidence else None,
        )

    def torque_bound(self, supply: PlanSupply | None) -> TorqueBound | None:
        """What bounded the torque in the windows (None: no states or no ramp before them)."""
        if not self.states or self.commanded_a is None:
            return None
        reported = {
            m: float(np.nanmean(np.abs(np.concatenate([s.current_a[m] for s in self.states]))))
            for m in MOTORS
        }
        return torque_bound(self.commanded_a, reported, supply)

    def predicted(self, key: str) -> np.ndarray:
        """One field of the predictions (``scale_n``, ``fx_n``, ``fy_n``) over every window."""
        return _concatenate([getattr(p, key) for p in self.predictions])

    def result(
        self,
        configuration: str,
        repeat: int | None,
        complete: bool,
        supply: PlanSupply | None,
        missing: int = 0,
    ) -> RepeatResult:
        """The repeat's means (None where nothing was there to average); ``missing``: readings
        planned but not typed."""
        scale_n = self.predicted("scale_n")
        return RepeatResult(
            configuration=configuration,
            repeat=repeat,
            complete=complete,
            windows=self.windows,
            measured_n=_mean(np.array([v for w in self.windows for v in w.samples_n])),
            predicted_scale_n=_mean(scale_n),
            predicted_fx_n=_mean(self.predicted("fx_n")),
            predicted_fy_n=_mean(self.predicted("fy_n")),
            model_only_scale_n=_mean(np.array([m[0] for m in self.model_only])),
            model_only_fx_n=_mean(np.array([m[1] for m in self.model_only])),
            live_scale_n=_mean(self.live_n),
            motor_states=len(scale_n),
            q_rad=_mean_angles(self.predictions),
            readings_missing=missing,
            torque_bound=self.torque_bound(supply),
        )


def _mean_angles(predictions: Sequence[Prediction]) -> dict[str, float] | None:
    """Mean link angles A and D over the predictions' states (None: no states)."""
    if not sum(len(p.fx_n) for p in predictions):
        return None
    return {m: float(np.mean(np.concatenate([p.q_rad[m] for p in predictions]))) for m in MOTORS}


def _difference(measured: Summary, predicted: Summary) -> tuple[float | None, float | None]:
    """Measured minus predicted (N) and that relative to |predicted|."""
    if measured.mean is None or predicted.mean is None:
        return None, None
    difference = measured.mean - predicted.mean
    return difference, (difference / abs(predicted.mean) if predicted.mean else None)


def _expectation(rule: Rule, predicted: Summary, comparison: Comparison) -> str:
    if predicted.mean is None:
        return rule.rule_text()
    if isinstance(rule, NormalisedErrorRule):
        p, m = comparison.prediction, comparison.measurement
        if p is None or m is None:
            return rule.rule_text()
        return rule.expectation_text(predicted.mean, p.U_n, m.U_n, m.k)
    return rule.expectation_text(predicted.mean)


def _pose_before(steps: Sequence[PlanStep], index: int) -> PlannedPose | None:
    """The planned pose in effect at plan step ``index`` (None: no pose yet)."""
    posing = latest_before(steps, index, POSING)
    return posing.pose_after() if posing is not None else None


def _at_largest(states: MotorSamples, prediction: Prediction) -> MotorSamples:
    """The state of the largest predicted scale reading (a peak-hold reading's)."""
    pick = largest_at(prediction)
    if pick is None:
        return states
    return MotorSamples(
        states.time_ns[pick],
        {m: v[pick] for m, v in states.position_rad.items()},
        {m: v[pick] for m, v in states.current_a.items()},
    )


def _ramp_before(steps: Sequence[PlanStep], index: int) -> RampCurrentStep | None:
    """The current ramp before plan step ``index`` (its planned prediction and currents)."""
    ramp = latest_before(steps, index, (RampCurrentStep,))
    return ramp if isinstance(ramp, RampCurrentStep) else None


def _ramps(steps: Sequence[PlanStep]) -> list[RampCurrentStep]:
    """The configuration's ramps that load the foot, in plan order."""
    return [s for s in steps if isinstance(s, RampCurrentStep) and s.params.predicted_scale_n > 0]


def _planned_pose(steps: Sequence[PlanStep]) -> PlannedPose | None:
    """The pose the configuration's first sample is taken at (else its last pose)."""
    first = next((s.index for s in steps if isinstance(s, SampleScaleStep)), 1 << 62)
    return _pose_before(steps, first)


def _outcome(configs: Sequence[ConfigurationResult], run: str) -> Outcome:
    """fail if a configuration failed, else aborted unless the run completed, else not judged
    when no check said anything (none asked, or all SKIPPED), else pass."""
    if any(c.verdict is Verdict.FAIL for c in configs):
        return Outcome.FAIL
    if run != "completed":
        return Outcome.ABORTED
    if not any(check.judged for c in configs for check in c.checks):
        return Outcome.NOT_JUDGED
    return Outcome.PASS


def _tally(checks: Sequence[Check]) -> str:
    """``5 PASS, 1 FAIL``: how many checks got each verdict."""
    return ", ".join(
        f"{sum(c.verdict is v for c in checks)} {v.value}"
        for v in Verdict
        if any(c.verdict is v for c in checks)
    )


def _why_unfinished(source: RunSource, ran: Span) -> str:
    """Why a configuration did not finish, in words."""
    outcome, reason = run_outcome(source.lifecycle)
    if not ran.started:
        return f"not reached: the run {outcome} before it started"
    return f"the run {outcome} before the configuration finished ({reason})"


def _baseline(configs: Sequence[ConfigurationResult]) -> ConfigurationResult | None:
    """The configuration named ``baseline``, else the first."""
    return next((c for c in configs if c.name == "baseline"), configs[0] if configs else None)


def _traces(
    source: RunSource, tables: Tables, configuration: str, repeats: Sequence[Repeat]
) -> list[RepeatTrace]:
    """The plot series of every repeat of a configuration that started."""
    traces = [repeat_trace(source, tables, configuration, r.steps, r.result) for r in repeats]
    return [t for t in traces if t is not None]


def _per_leg(source: RunSource, legs: Sequence[str]) -> list[ConfigurationResult]:
    """Every configuration judged leg by leg (a rig with legs): one entry per leg, named."""
    out = []
    for leg in legs:
        analyser = _RunAnalyser(source, leg)
        for config in source.configurations:
            result, _ = analyser.configuration(config)
            out.append(replace(result, leg=leg))
    return sorted(out, key=lambda r: [c.name for c in source.configurations].index(r.name))


def analyse_run(source: RunSource, label: str | None = None) -> RunReport:
    """The report of one run log: every configuration judged, ratios, warnings, plot series."""
    analyser = _RunAnalyser(source)
    configs: list[ConfigurationResult] = []
    traces: list[RepeatTrace] = []
    warnings: list[str] = []
    if source.plan.legs:
        configs = _per_leg(source, source.plan.legs)
    for config in [] if source.plan.legs else source.configurations:
        result, repeats = analyser.configuration(config)
        configs.append(result)
        traces.extend(_traces(source, analyser.tables, config.name, repeats))
        warnings.extend(config_warnings(source.steps, result))
    baseline = _baseline(configs)
    outcome, reason = run_outcome(source.lifecycle)
    if _outcome(configs, outcome) is Outcome.NOT_JUDGED:
        warnings.append(
            "nothing was judged: the protocol asks for no expectation this log can answer "
            "(no scale samples to compare, no walking expectations)"
        )
    warnings.extend(sensitivity_warnings(source.plan))
    predicted_ratios, other_end_ratios = (
        analyser.ratio_predictions(baseline.name) if baseline else ({}, {})
    )
    return RunReport(
        label=label or source.path.name,
        log_name=source.path.name,
        sha256=source.sha256,
        size_bytes=source.size_bytes,
        protocol=source.protocol,
        rig=source.rig,
        simulated=source.simulated,
        rehearsal=source.rehearsal,
        software_version=source.software_version,
        git_describe=source.git_describe,
        start_ns=source.start_ns,
        end_ns=source.end_ns,
        run_outcome=outcome,
        run_reason=reason,
        outcome=_outcome(configs, outcome),
        marginal_band=source.marginal_band,
        scale_sign=source.scale_sign,
        baseline=baseline.name if baseline else None,
        configurations=tuple(configs),
        ratios=tuple(ratios(configs, baseline, predicted_ratios, other_end_ratios))
        if baseline
        else (),
        warnings=tuple(warnings),
        integrity=tuple(source.integrity),
        traces=tuple(traces),
        ordering=ordering(configs),
        budget=tuple(source.plan.uncertainty.describe()),
        rig_calibration=rig_calibration(source),
    )

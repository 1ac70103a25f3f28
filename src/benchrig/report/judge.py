"""Judge: a configuration's verdict and the words that explain it, ratios to the baseline, the
cross-check of the recomputed prediction against the live one, and the run's warnings.

``judge_force`` is the force check as a small pure function: measured against predicted on
E_n or on the tolerance, whichever the configuration's rule is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from benchrig.model import Propagated
from benchrig.plan import PlanStep, SampleScaleStep
from benchrig.report.checks import Check
from benchrig.report.results import ConfigurationResult, CrossCheck, RatioRow
from benchrig.report.source import Lifecycle
from benchrig.report.stats import Ratio, Summary, ratio
from benchrig.report.verdict import NormalisedErrorRule, Tolerance, Verdict

#: A configuration's rule: the normalised error or the tolerance.
Rule = Tolerance | NormalisedErrorRule

#: The recomputed and the live prediction agree within max(this, CROSS_CHECK_REL x |live|).
CROSS_CHECK_ABS_N = 0.05
CROSS_CHECK_REL = 0.005
#: What a log without the end of its run is said to be.
CUT_SHORT = "the log ends without the end of the run (cut short?)"


def judge_force(rule: Rule, measured_n: float, predicted_n: float, en: float | None) -> Verdict:
    """PASS, MARGINAL or FAIL of a measured mean force against its prediction: on ``en`` (the
    normalised error; None fails) or within the tolerance."""
    if isinstance(rule, NormalisedErrorRule):
        return rule.judge(math.nan if en is None else en)
    return rule.judge(measured_n, predicted_n)


def verdict(
    rule: Rule,
    run_outcome: str | None,
    *,
    started: bool,
    finished: bool,
    measured: Summary,
    predicted: Summary,
    repeats: tuple[int, int],
    en: float | None = None,
) -> tuple[Verdict, str]:
    """The verdict of one configuration and why (``repeats``: complete of planned)."""
    if not finished:
        return _unfinished(run_outcome, started, repeats)
    if measured.n == 0 or measured.mean is None:
        return Verdict.SKIPPED, "no scale samples: the protocol samples nothing here"
    if predicted.mean is None:
        return Verdict.FAIL, "no prediction: no motor states were reported in the windows"
    if isinstance(rule, NormalisedErrorRule) and en is None:
        return Verdict.FAIL, "no normalised error: the uncertainties could not be propagated"
    return judge_force(rule, measured.mean, predicted.mean, en), ""


def force_check(config: ConfigurationResult) -> Check:
    """The pull test's comparison as a check (``force``): the configuration's pull verdict,
    measured mean scale force, the limit it is held to, and its words."""
    return Check(
        name="force",
        verdict=config.verdict,
        measured=config.measured.mean,
        limit=config.limit_n,
        unit="N",
        detail=f"{config.expectation}: {config.finding}",
        bound="tolerance",
        rule=config.tolerance.rule_text(),
    )


def _unfinished(
    run_outcome: str | None, started: bool, repeats: tuple[int, int]
) -> tuple[Verdict, str]:
    done = f"({repeats[0]} of {repeats[1]} repeats complete)"
    if started and run_outcome == "completed":
        return Verdict.ABORTED, f"the log does not show this configuration finishing {done}"
    ended = f"the run {run_outcome}" if run_outcome else CUT_SHORT
    if started:
        return Verdict.ABORTED, f"{ended} before this configuration finished {done}"
    return Verdict.SKIPPED, f"not reached: {ended} before it started"


def finding(
    judgement: Verdict,
    reason: str,
    measured: Summary,
    difference: float | None,
    relative: float | None,
    en: float | None = None,
) -> str:
    """What was measured, in words, against the prediction."""
    if measured.mean is None:
        return reason or "no samples"
    text = _measured_text(measured)
    if difference is not None:
        text += f", {difference:+.1f} N"
        if relative is not None:
            text += f" ({relative * 100:+.1f} %)"
        text += " from the prediction"
    if en is not None and math.isfinite(en):
        text += f", E_n = {en:+.2f}"
    if judgement in (Verdict.ABORTED, Verdict.SKIPPED) or reason:
        text += f"; {judgement.value}: {reason}"
    return text


def _measured_text(measured: Summary) -> str:
    if measured.half_width is not None:
        return (
            f"measured {measured.mean:.1f} ± {measured.half_width:.1f} N "
            f"(95 % CI, n = {measured.n})"
        )
    return f"measured {measured.mean:.1f} N (n = {measured.n}, no interval from one repeat)"


def cross_check(live: np.ndarray, recomputed: np.ndarray) -> CrossCheck:
    """The recomputed prediction against the log's live one at the same samples."""
    if len(live) == 0 or len(recomputed) != len(live):
        return CrossCheck(0, None, CROSS_CHECK_ABS_N)
    diff = np.abs(recomputed - live)
    finite = diff[np.isfinite(diff)]
    limit = max(CROSS_CHECK_ABS_N, CROSS_CHECK_REL * float(np.nanmax(np.abs(live))))
    worst = float(finite.max()) if len(finite) == len(diff) else math.inf
    return CrossCheck(len(live), worst, limit)


def _baseline_row(config: ConfigurationResult, other_end: Propagated | None) -> RatioRow:
    """The baseline against itself: 1 wherever it has a value."""

    def one(value: float | None) -> Ratio:
        return Ratio(1.0, 0.0) if value else Ratio(None, None)

    return RatioRow(
        config.name,
        one(config.measured.mean),
        one(config.predicted.mean),
        one(config.model_only_n),
        one(config.published_force_n),
        config.published_force_n,
        config.published_uncertainty_n,
        one(other_end.value if other_end else None),
    )


def _u_measured(config: ConfigurationResult) -> float | None:
    """The measured mean's standard uncertainty: u_m (scatter, display step, accuracy) where
    the report has it, else the standard error of the repeats."""
    found = config.comparison.measurement
    return found.u_n if found is not None else config.measured.sem


def _propagated(value: Ratio, found: Propagated | None) -> Ratio:
    """The ratio of the means with the uncertainty propagated jointly through the model."""
    if value.value is None or found is None:
        return Ratio(value.value, None)
    return Ratio(value.value, found.u)


def _ratio_row(
    config: ConfigurationResult,
    base: ConfigurationResult,
    predicted: Propagated | None,
    other_end: Propagated | None,
) -> RatioRow:
    return RatioRow(
        configuration=config.name,
        measured=ratio(
            config.measured.mean, base.measured.mean, _u_measured(config), _u_measured(base)
        ),
        predicted=_propagated(ratio(config.predicted.mean, base.predicted.mean), predicted),
        model_only=ratio(config.model_only_n, base.model_only_n),
        published=ratio(
            config.published_force_n,
            base.published_force_n,
            config.published_uncertainty_n,
            base.published_uncertainty_n,
        ),
        published_force_n=config.published_force_n,
        published_uncertainty_n=config.published_uncertainty_n,
        predicted_other_end=Ratio(other_end.value, other_end.u) if other_end else Ratio(None, None),
    )


def ratios(
    configs: Sequence[ConfigurationResult],
    baseline: ConfigurationResult,
    predicted: Mapping[str, Propagated],
    other_end: Mapping[str, Propagated],
) -> list[RatioRow]:
    """Every configuration against the baseline: measured, predicted (with the uncertainties
    propagated jointly, ``predicted``; at the stance's other end, ``other_end``) and published
    ratios."""
    return [
        _baseline_row(c, other_end.get(c.name))
        if c is baseline
        else _ratio_row(c, baseline, predicted.get(c.name), other_end.get(c.name))
        for c in configs
    ]


def run_outcome(life: Lifecycle) -> tuple[str, str]:
    """How the run ended and why (``unknown`` for a log without its end)."""
    if life.outcome:
        return life.outcome, life.reason or ""
    return "unknown", CUT_SHORT


def config_warnings(steps: Sequence[PlanStep], result: ConfigurationResult) -> list[str]:
    """Warnings of one configuration: the cross-check failed, windows short of samples."""
    out = []
    if result.cross_check.agrees is False:
        out.append(
            f"{result.name}: the prediction recomputed from the motor states differs from the "
            f"log's /model/prediction by up to {result.cross_check.max_abs_difference_n:.3f} N "
            f"(limit {result.cross_check.limit_n:.3f} N): check the calibration and torque "
            "constants in the log"
        )
    wanted = {s.index: s.params.samples for s in steps if isinstance(s, SampleScaleStep)}
    for repeat in result.repeats:
        if repeat.readings_missing:
            continue  # typed readings skipped or not asked: said once below
        kept: dict[int, int] = {}
        for window in repeat.windows:  # a step of typed readings has a window per reading
            kept[window.step_index] = kept.get(window.step_index, 0) + len(window.samples_n)
        for index, count in kept.items():
            planned = wanted.get(index)
            if planned is not None and count < planned:
                out.append(
                    f"{result.name} repeat {_repeat_text(repeat.repeat)}: the sampled window holds "
                    f"{count} of {planned} planned samples"
                )
    return out + _missing_readings(result)


def _missing_readings(config: ConfigurationResult) -> list[str]:
    """A warning when typed readings were planned but not typed (skipped, or not asked after
    the hold limit): the means are of the readings typed, none is made up."""
    missing = [(r.repeat, r.readings_missing) for r in config.repeats if r.readings_missing]
    if not missing:
        return []
    where = ", ".join(f"repeat {_repeat_text(r)}: {n}" for r, n in missing)
    total = sum(n for _, n in missing)
    return [
        f"{config.name}: {total} reading{'s' if total > 1 else ''} missing ({where}), skipped "
        "or not asked; the means are of the readings typed"
    ]


def _repeat_text(repeat: int | None) -> str:
    return "-" if repeat is None else str(repeat + 1)

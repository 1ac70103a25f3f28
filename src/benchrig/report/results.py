"""The results of a report as plain frozen data: what the renderers (HTML, Markdown, JSON,
JUnit) and the console print. Analysis builds these; nothing here computes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from benchrig.model import LinkLengths, Measured, Propagated
from benchrig.plan import PlannedPose
from benchrig.report.checks import Check
from benchrig.report.rig_calibration import RigCalibration
from benchrig.report.stats import Ratio, Summary
from benchrig.report.supply import TorqueBound
from benchrig.report.verdict import NormalisedErrorRule, Tolerance, Verdict
from benchrig.report.walk_gather import WalkSeries

#: Version of the JSON report; bump on any change that is not a pure addition.
SCHEMA_VERSION = "1"


class Outcome(StrEnum):
    """The top-level outcome of a report (JSON ``outcome``): ``not_judged`` when nothing was
    judged (no expectation asked, or every one SKIPPED), which is no pass."""

    PASS = "pass"
    FAIL = "fail"
    ABORTED = "aborted"
    NOT_JUDGED = "not_judged"

    @property
    def exit_code(self) -> int:
        """0 pass or not judged (nothing failed); 1 fail or aborted (the expectations could not
        all be confirmed)."""
        return 0 if self in (Outcome.PASS, Outcome.NOT_JUDGED) else 1

    @property
    def word(self) -> str:
        """The outcome as reports and the console write it: ``PASS``, ``NOT JUDGED`` ..."""
        return self.value.replace("_", " ").upper()


@dataclass(frozen=True)
class Window:
    """One ``sample_scale`` step that ended well: its time span and the samples it kept."""

    step_index: int
    start_ns: int
    end_ns: int
    sample_times_ns: tuple[int, ...]
    samples_n: tuple[float, ...]


@dataclass(frozen=True)
class RepeatResult:
    """One repeat of one configuration: measured and predicted scale force over its windows."""

    configuration: str
    repeat: int | None
    complete: bool  # every planned step of the repeat ended well
    windows: tuple[Window, ...]
    measured_n: float | None  # mean of the kept samples
    predicted_scale_n: float | None  # mean over the reported motor states in the windows
    predicted_fx_n: float | None
    predicted_fy_n: float | None
    model_only_scale_n: float | None  # commanded current at the planned pose (plan.json)
    model_only_fx_n: float | None
    live_scale_n: float | None  # mean of the log's /model/prediction in the windows
    motor_states: int
    q_rad: dict[str, float] | None  # mean link angles A and D over the windows
    readings_missing: int = 0  # typed readings planned but skipped or not asked
    torque_bound: TorqueBound | None = None  # what bounded the torque (None: no states)

    @property
    def samples_n(self) -> tuple[float, ...]:
        """Every kept sample of the repeat, N."""
        return tuple(v for w in self.windows for v in w.samples_n)


@dataclass(frozen=True)
class CrossCheck:
    """The recomputed prediction against the log's live ``/model/prediction`` at its samples."""

    samples: int
    max_abs_difference_n: float | None
    limit_n: float

    @property
    def agrees(self) -> bool | None:
        """None when there was nothing to compare."""
        if self.samples == 0 or self.max_abs_difference_n is None:
            return None
        return self.max_abs_difference_n <= self.limit_n


@dataclass(frozen=True)
class Comparison:
    """Both uncertainties of one configuration's comparison and its normalised error
    E_n = (measured - predicted) / √(U_m² + U_p²) (None where they could not be had)."""

    prediction: Propagated | None  # u_p of the judged prediction and its budget
    measurement: Measured | None  # u_m of the measured mean and its budget
    en: float | None
    other_end: Propagated | None = None  # the planned prediction at the stance's other end


NO_COMPARISON = Comparison(None, None, None)


@dataclass(frozen=True)
class ConfigurationResult:
    """One configuration over its repeats, with its verdict and the words that explain it."""

    name: str
    preset: str
    lengths: LinkLengths
    tolerance: Tolerance
    verdict: Verdict
    reason: str  # why SKIPPED / ABORTED / FAIL without numbers; "" otherwise
    expectation: str  # the rule with numbers
    finding: str  # what was measured, in words
    measured: Summary
    predicted: Summary  # over repeats, of the reported-state prediction (scale reading)
    predicted_fx_n: float | None
    model_only_n: float | None
    live_n: float | None
    difference_n: float | None
    relative_error: float | None
    limit_n: float | None
    published_force_n: float | None
    published_uncertainty_n: float | None
    repeats: tuple[RepeatResult, ...]
    planned_repeats: int
    cross_check: CrossCheck
    pose: PlannedPose | None  # the planned pose the samples are taken at (the force map's)
    duration_s: float
    start_ns: int | None
    #: Every expectation judged here (report.json ``checks``): the pull test's ``force`` where
    #: the configuration samples the scale, the walking checks where it walks.
    checks: tuple[Check, ...] = ()
    walks: tuple[WalkSeries, ...] = field(default=(), repr=False)
    leg: str | None = None  # the leg judged, on a rig with legs (None: the one leg)

    @property
    def title(self) -> str:
        """The configuration's name for people: with its leg on a rig with legs."""
        return f"{self.name} ({self.leg} leg)" if self.leg else self.name

    criterion: str = "tolerance"  # en | tolerance: what the verdict is on
    rule: Tolerance | NormalisedErrorRule | None = None  # None: the tolerance
    comparison: Comparison = NO_COMPARISON

    @property
    def judged_by(self) -> Tolerance | NormalisedErrorRule:
        """The rule the verdict applied."""
        return self.rule or self.tolerance

    @property
    def allowed_n(self) -> float | None:
        """The largest |measured - predicted| the rule accepts: √(U_m² + U_p²) on E_n, the
        tolerance's limit otherwise (None: not known)."""
        if self.criterion != "en":
            return self.limit_n
        p, m = self.comparison.prediction, self.comparison.measurement
        return None if p is None or m is None else math.hypot(p.U_n, m.U_n)


#: A ratio that could not be had.
NO_RATIO = Ratio(None, None)


@dataclass(frozen=True)
class RatioRow:
    """One configuration against the baseline: measured, predicted and published ratios."""

    configuration: str
    measured: Ratio
    predicted: Ratio
    model_only: Ratio
    published: Ratio
    published_force_n: float | None
    published_uncertainty_n: float | None
    predicted_other_end: Ratio = NO_RATIO  # planned, at the stance's other end


@dataclass(frozen=True)
class Ordering:
    """The configurations in increasing force, published, predicted (at the stance's chosen
    end, and at its other end) and measured, and whether the published order is reproduced
    (None: nothing published to compare with)."""

    published: tuple[str, ...]
    predicted: tuple[str, ...]
    predicted_other_end: tuple[str, ...]
    measured: tuple[str, ...]
    reproduced_by_prediction: bool | None
    reproduced_by_measurement: bool | None
    reproduced_at_other_end: bool | None
    words: str


@dataclass(frozen=True)
class RepeatTrace:
    """Time series of one repeat for its plot (seconds from the repeat's first step)."""

    configuration: str
    repeat: int | None
    t0_ns: int
    motor_t_s: dict[str, np.ndarray]
    current_a: dict[str, np.ndarray]
    command_t_s: dict[str, np.ndarray]
    command_current_a: dict[str, np.ndarray]
    scale_t_s: np.ndarray
    scale_n: np.ndarray
    kept_t_s: np.ndarray
    kept_n: np.ndarray
    windows_s: tuple[tuple[float, float], ...]
    predicted_scale_n: float | None


@dataclass(frozen=True)
class RunReport:
    """The analysis of one log."""

    label: str
    log_name: str
    sha256: str
    size_bytes: int
    protocol: str
    rig: str
    simulated: bool
    software_version: str
    git_describe: str
    start_ns: int | None
    end_ns: int | None
    run_outcome: str  # completed | aborted | interrupted | unknown
    run_reason: str
    outcome: Outcome
    marginal_band: float
    scale_sign: int
    baseline: str | None
    configurations: tuple[ConfigurationResult, ...]
    ratios: tuple[RatioRow, ...]
    warnings: tuple[str, ...]
    integrity: tuple[str, ...]
    traces: tuple[RepeatTrace, ...] = field(repr=False, default=())
    rehearsal: bool = False  # a person answered the prompts of a simulated rig
    ordering: Ordering | None = None
    budget: tuple[str, ...] = ()  # the rig's uncertainty budget in words
    rig_calibration: RigCalibration | None = None  # the rig was written by benchrig calibrate

    @property
    def rig_kind(self) -> str:
        """How the rig is described beside its name: hardware, simulated, or a rehearsal."""
        if not self.simulated:
            return "hardware"
        return "simulated, rehearsal: a person at the twin" if self.rehearsal else "simulated"

    @property
    def duration_s(self) -> float:
        """From the run's start to its end (or the last message), s."""
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def count(self, verdict: Verdict) -> int:
        """How many configurations got ``verdict``."""
        return sum(1 for c in self.configurations if c.verdict is verdict)


@dataclass(frozen=True)
class TrendPoint:
    """One configuration in one run of a trend."""

    run_label: str
    start_ns: int | None
    verdict: Verdict
    measured_n: float | None
    half_width_n: float | None
    predicted_n: float | None
    relative_error: float | None


@dataclass(frozen=True)
class Trend:
    """Runs of one protocol in time order, per configuration."""

    protocol: str
    run_labels: tuple[str, ...]
    series: tuple[tuple[str, tuple[TrendPoint, ...]], ...]  # (configuration, points)


@dataclass(frozen=True)
class Report:
    """A report over one or more logs."""

    runs: tuple[RunReport, ...]
    trends: tuple[Trend, ...]

    @property
    def outcome(self) -> Outcome:
        """fail if any run failed, else aborted if any run aborted, else pass if any run
        passed, else not judged."""
        outcomes = {run.outcome for run in self.runs}
        for worst in (Outcome.FAIL, Outcome.ABORTED, Outcome.PASS):
            if worst in outcomes:
                return worst
        return Outcome.NOT_JUDGED

    @property
    def exit_code(self) -> int:
        """0 when everything passes, 1 otherwise."""
        return self.outcome.exit_code

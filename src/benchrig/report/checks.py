"""One judged expectation of a configuration (report.json ``checks``): what was measured, the
limit it is held to, the verdict and a sentence saying so.

A check with an upper limit (tracking, flatness, speed band, force ratio) passes at or below it
and is MARGINAL above (1 - marginal band) of it; one with a lower limit (work alignment, drag
force) passes at or above it and is MARGINAL below (1 + marginal band) of it. The pull test's
comparison is a check too (``force``), its verdict the pull test's own (``benchrig.report.judge``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

from benchrig.report.verdict import Verdict

Bound = Literal["max", "min", "tolerance"]

#: Verdicts from worst to best: a configuration takes the worst of its checks.
_SEVERITY = (Verdict.FAIL, Verdict.ABORTED, Verdict.MARGINAL, Verdict.PASS, Verdict.SKIPPED)


@dataclass(frozen=True)
class Shown:
    """How a check's sentence writes its SI numbers: times ``scale``, in ``unit``."""

    scale: float = 1.0
    unit: str | None = None  # None: the check's own unit
    digits: int = 2


@dataclass(frozen=True)
class Check:
    """One expectation judged: ``name`` (``tracking_rms``, ``work_alignment.A``, ``force`` ...),
    ``measured`` against ``limit`` in ``unit``, and ``detail`` in words."""

    name: str
    verdict: Verdict
    measured: float | None
    limit: float | None
    unit: str
    detail: str
    bound: Bound = "max"
    rule: str = ""  # the expectation without this run's numbers (a JUnit test-case name)

    @property
    def judged(self) -> bool:
        """PASS, MARGINAL or FAIL: the check said something about the bench."""
        return self.verdict in (Verdict.PASS, Verdict.MARGINAL, Verdict.FAIL)


def judge_bound(measured: float, limit: float, bound: Bound, marginal_band: float) -> Verdict:
    """PASS / MARGINAL / FAIL of a measured value against an upper (``max``) or lower (``min``)
    limit; a value that is not a number fails."""
    if not math.isfinite(measured):
        return Verdict.FAIL
    if bound == "max":
        if measured > limit:
            return Verdict.FAIL
        return Verdict.MARGINAL if measured > (1.0 - marginal_band) * limit else Verdict.PASS
    if measured < limit:
        return Verdict.FAIL
    return Verdict.MARGINAL if measured < (1.0 + marginal_band) * limit else Verdict.PASS


def measured_check(
    name: str,
    measured: float,
    limit: float,
    unit: str,
    bound: Bound,
    marginal_band: float,
    *,
    what: str,
    shown: Shown = Shown(),
    extra: str = "",
) -> Check:
    """A check of ``measured`` against ``limit`` (SI) with its sentence: "<what> M <u> against
    <= L <u>: VERDICT"; ``shown`` writes the numbers in friendlier units (mm, mm/s, %)."""
    verdict = judge_bound(measured, limit, bound, marginal_band)
    unit_text = shown.unit if shown.unit is not None else unit
    sign = "<=" if bound == "max" else ">="

    def text(value: float) -> str:
        return f"{value * shown.scale:.{shown.digits}f} {unit_text}".rstrip()

    rule = f"{what} {sign} {text(limit)}"
    detail = f"{what} {text(measured)} against {sign} {text(limit)}: {verdict.value}"
    if extra:
        detail += f" ({extra})"
    return Check(name, verdict, measured, limit, unit, detail, bound, rule)


def skipped_check(name: str, limit: float | None, unit: str, why: str, bound: Bound) -> Check:
    """A check asked for that the log cannot answer (no walk, no load, no samples)."""
    return Check(name, Verdict.SKIPPED, None, limit, unit, f"not judged: {why}", bound, name)


def aborted_check(name: str, limit: float | None, unit: str, why: str, bound: Bound) -> Check:
    """A check the run ended before it could be judged."""
    return Check(name, Verdict.ABORTED, None, limit, unit, why, bound, name)


def worst(verdicts: Iterable[Verdict]) -> Verdict:
    """The worst of ``verdicts`` (FAIL over ABORTED over MARGINAL over PASS over SKIPPED);
    SKIPPED when there are none."""
    found = set(verdicts)
    return next((v for v in _SEVERITY if v in found), Verdict.SKIPPED)

"""Verdicts: how one measured force is judged against its prediction, and said in words.

Two criteria. ``en``: the normalised error E_n = (measured - predicted) / √(U_m² + U_p²) with
expanded uncertainties (ISO/IEC 17043): |E_n| <= 1 passes, MARGINAL when |E_n| > 1 -
marginal_band (still within). ``tolerance``: within max(abs, rel x |prediction|) of the
prediction, MARGINAL when the error uses more than (1 - marginal_band) of that tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum


class Verdict(StrEnum):
    """The outcome of one expectation (openhtf's vocabulary)."""

    PASS = "PASS"
    MARGINAL = "MARGINAL"
    FAIL = "FAIL"
    SKIPPED = "SKIPPED"
    ABORTED = "ABORTED"

    @property
    def failed(self) -> bool:
        """Whether this verdict fails the report (MARGINAL is within tolerance: it does not)."""
        return self is Verdict.FAIL


@dataclass(frozen=True)
class Tolerance:
    """The protocol's tolerance of one configuration and the protocol's marginal band."""

    abs_n: float
    rel: float
    marginal_band: float

    def limit_n(self, prediction_n: float) -> float:
        """The allowed |measured - predicted|: max(abs, rel x |prediction|), N."""
        return max(self.abs_n, self.rel * abs(prediction_n))

    def marginal_from_n(self, prediction_n: float) -> float:
        """The |error| above which a pass is MARGINAL, N."""
        return (1.0 - self.marginal_band) * self.limit_n(prediction_n)

    def judge(self, measured_n: float, prediction_n: float) -> Verdict:
        """PASS, MARGINAL or FAIL for one measured mean against one prediction."""
        if not (math.isfinite(measured_n) and math.isfinite(prediction_n)):
            return Verdict.FAIL
        error = abs(measured_n - prediction_n)
        if error > self.limit_n(prediction_n):
            return Verdict.FAIL
        if error > self.marginal_from_n(prediction_n):
            return Verdict.MARGINAL
        return Verdict.PASS

    def rule_text(self) -> str:
        """The rule without numbers, stable across runs (a JUnit test-case name)."""
        return (
            f"F_x at the scale within max({self.abs_n:g} N, {self.rel * 100:g} %) of the prediction"
        )

    def expectation_text(self, prediction_n: float) -> str:
        """The rule with the numbers of this prediction, e.g.
        "F_x within max(2 N, 10 % of 31.4 N) = 3.1 N of the prediction 31.4 N"."""
        return (
            f"F_x at the scale within max({self.abs_n:g} N, {self.rel * 100:g} % of "
            f"{prediction_n:.1f} N) = {self.limit_n(prediction_n):.1f} N of the prediction "
            f"{prediction_n:.1f} N"
        )


@dataclass(frozen=True)
class NormalisedErrorRule:
    """|E_n| <= 1 passes; MARGINAL when |E_n| is above 1 - marginal_band (still within)."""

    marginal_band: float
    k: float = 2.0

    def judge(self, en: float) -> Verdict:
        """PASS, MARGINAL or FAIL for one normalised error (NaN fails)."""
        if math.isnan(en) or abs(en) > 1.0:
            return Verdict.FAIL
        if abs(en) > 1.0 - self.marginal_band:
            return Verdict.MARGINAL
        return Verdict.PASS

    def rule_text(self) -> str:
        """The rule without numbers (a JUnit test-case name)."""
        return f"F_x at the scale within |E_n| <= 1 of the prediction (k = {self.k:g})"

    def expectation_text(
        self, prediction_n: float, u_p: float, u_m: float, k_m: float | None = None
    ) -> str:
        """The rule with this comparison's numbers (``u_p``, ``u_m``: expanded; ``k_m``: the
        measurement's coverage factor when it is not the rule's k)."""
        allowed = math.hypot(u_p, u_m)
        k_text = f"k = {self.k:g}"
        if k_m is not None and abs(k_m - self.k) > 1e-9:
            k_text = f"k = {self.k:g} and {k_m:.2f} (Student t)"
        return (
            f"|E_n| = |measured - {prediction_n:.1f} N| / √(U_m² + U_p²) <= 1 with "
            f"U_p = {u_p:.2f} N and U_m = {u_m:.2f} N ({k_text}): within "
            f"{allowed:.1f} N of the prediction"
        )

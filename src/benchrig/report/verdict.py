"""Verdicts: how one measured force is judged against its prediction, and said in words.

A measured F_x passes when it is within max(abs, rel x |prediction|) of the prediction; it is
MARGINAL when the error uses more than (1 - marginal_band) of that tolerance (still within it).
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

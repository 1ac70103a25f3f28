"""Statistics of repeated measurements: mean, standard deviation, Student-t interval, ratios.

Pure Python (``math``) on purpose: the report must be byte-identical every time it is rebuilt,
and scipy is not a dependency. The Student-t quantile comes from the regularised incomplete
beta function (Lentz's continued fraction) inverted by bisection, good to ~1e-12.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

#: Two-sided confidence level of every interval in the report.
CONFIDENCE = 0.95

_EPS = 1e-15
_TINY = 1e-300


def _beta_continued_fraction(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > _TINY else _TINY)
    h = d
    for m in range(1, 400):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = 1.0 + aa / c
        c = c if abs(c) > _TINY else _TINY
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > _TINY else _TINY)
        c = 1.0 + aa / c
        c = c if abs(c) > _TINY else _TINY
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            break
    return h


def regularized_beta(x: float, a: float, b: float) -> float:
    """I_x(a, b), the regularised incomplete beta function, for 0 <= x <= 1 and a, b > 0."""
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"x must be in [0, 1], got {x!r}")
    if x in (0.0, 1.0):
        return x
    log_front = (
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    )
    front = math.exp(log_front)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _beta_continued_fraction(a, b, x) / a
    return 1.0 - front * _beta_continued_fraction(b, a, 1.0 - x) / b


def student_t_cdf(t: float, df: float) -> float:
    """P(T <= t) for Student's t with ``df`` degrees of freedom."""
    if df <= 0:
        raise ValueError(f"degrees of freedom must be > 0, got {df!r}")
    tail = 0.5 * regularized_beta(df / (df + t * t), 0.5 * df, 0.5)
    return 1.0 - tail if t >= 0 else tail


def student_t_quantile(p: float, df: float) -> float:
    """The t with P(T <= t) = p (e.g. p = 0.975, df = 4 gives 2.776), by bisection."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"probability must be in (0, 1), got {p!r}")
    if p < 0.5:
        return -student_t_quantile(1.0 - p, df)
    if p == 0.5:
        return 0.0
    low, high = 0.0, 1.0
    while student_t_cdf(high, df) < p:
        low, high = high, high * 2.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if student_t_cdf(mid, df) < p:
            low = mid
        else:
            high = mid
        if high - low <= 1e-13 * max(1.0, high):
            break
    return 0.5 * (low + high)


@dataclass(frozen=True)
class Summary:
    """Mean of ``n`` values with its spread and two-sided 95 % Student-t interval.

    ``sd`` is the sample standard deviation (n - 1); ``sd``, ``sem``, ``t`` and the interval are
    None for fewer than two values (no spread can be estimated from one).
    """

    n: int
    mean: float | None
    sd: float | None
    sem: float | None
    t: float | None
    ci_low: float | None
    ci_high: float | None

    @property
    def half_width(self) -> float | None:
        """Half the width of the 95 % interval (the "±" of the report)."""
        if self.ci_low is None or self.ci_high is None:
            return None
        return 0.5 * (self.ci_high - self.ci_low)


def summarise(values: Sequence[float], confidence: float = CONFIDENCE) -> Summary:
    """Mean, standard deviation and Student-t interval of the finite ``values``."""
    data = [float(v) for v in values if math.isfinite(v)]
    n = len(data)
    if n == 0:
        return Summary(0, None, None, None, None, None, None)
    mean = math.fsum(data) / n
    if n == 1:
        return Summary(1, mean, None, None, None, None, None)
    sd = math.sqrt(math.fsum((v - mean) ** 2 for v in data) / (n - 1))
    sem = sd / math.sqrt(n)
    t = student_t_quantile(0.5 + 0.5 * confidence, n - 1)
    return Summary(n, mean, sd, sem, t, mean - t * sem, mean + t * sem)


@dataclass(frozen=True)
class Ratio:
    """``value`` = numerator / denominator with its standard uncertainty (None if unknown)."""

    value: float | None
    uncertainty: float | None


def ratio(
    numerator: float | None,
    denominator: float | None,
    u_numerator: float | None = None,
    u_denominator: float | None = None,
) -> Ratio:
    """A ratio with first-order propagation of independent uncertainties:
    u_r = |r| sqrt((u_a / a)^2 + (u_b / b)^2); the uncertainty is None if either is unknown."""
    if numerator is None or denominator is None or denominator == 0.0:
        return Ratio(None, None)
    if not (math.isfinite(numerator) and math.isfinite(denominator)):
        return Ratio(None, None)
    value = numerator / denominator
    if u_numerator is None or u_denominator is None or numerator == 0.0:
        return Ratio(value, None)
    rel = math.hypot(u_numerator / numerator, u_denominator / denominator)
    return Ratio(value, abs(value) * rel)

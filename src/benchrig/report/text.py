"""Numbers and times as the report prints them: one place, so every output agrees."""

from __future__ import annotations

import math
from collections.abc import Sequence
from datetime import UTC, datetime

from benchrig.report.stats import Ratio, Summary

DASH = "–"


def force(value: float | None, digits: int = 1) -> str:
    """``24.8 N``, or a dash for no value."""
    if value is None or not math.isfinite(value):
        return DASH
    return f"{value:.{digits}f} N"


def signed_force(value: float | None, digits: int = 1) -> str:
    """``+1.2 N`` / ``−1.2 N``."""
    if value is None or not math.isfinite(value):
        return DASH
    return f"{value:+.{digits}f} N"


def percent(fraction: float | None, digits: int = 1, signed: bool = True) -> str:
    """A fraction as ``+4.1 %``."""
    if fraction is None or not math.isfinite(fraction):
        return DASH
    return f"{fraction * 100:+.{digits}f} %" if signed else f"{fraction * 100:.{digits}f} %"


def interval(summary: Summary, digits: int = 1) -> str:
    """``24.8 ± 0.9 N`` (mean ± 95 % half-width), ``24.8 N`` with one value, a dash with none."""
    if summary.mean is None:
        return DASH
    if summary.half_width is None:
        return f"{summary.mean:.{digits}f} N"
    return f"{summary.mean:.{digits}f} ± {summary.half_width:.{digits}f} N"


def ci_bounds(summary: Summary, digits: int = 1) -> str:
    """``[23.4, 26.2] N`` or a dash."""
    if summary.ci_low is None or summary.ci_high is None:
        return DASH
    return f"[{summary.ci_low:.{digits}f}, {summary.ci_high:.{digits}f}] N"


def plain(value: float | None, digits: int = 2) -> str:
    """A bare number or a dash."""
    if value is None or not math.isfinite(value):
        return DASH
    return f"{value:.{digits}f}"


def ratio_text(value: Ratio, digits: int = 3) -> str:
    """``1.168 ± 0.040`` (standard uncertainty), ``1.168`` without one, a dash without a value."""
    if value.value is None:
        return DASH
    if value.uncertainty is None:
        return f"{value.value:.{digits}f}"
    return f"{value.value:.{digits}f} ± {value.uncertainty:.{digits}f}"


def repeat_text(repeat: int | None) -> str:
    """Repeats count from 1 in print (0-based in the log)."""
    return DASH if repeat is None else str(repeat + 1)


def iso_utc(ns: int | None) -> str:
    """ISO 8601 UTC time of a log time (ns since the epoch), to the microsecond."""
    if ns is None:
        return DASH
    seconds, rest = divmod(int(ns), 1_000_000_000)
    stamp = datetime.fromtimestamp(seconds, tz=UTC).replace(microsecond=rest // 1000)
    return stamp.isoformat().replace("+00:00", "Z")


#: How a check's SI value is written: unit -> (factor, shown unit, digits).
_CHECK_UNITS: dict[str, tuple[float, str, int]] = {
    "m": (1000.0, "mm", 2),
    "m/s": (1000.0, "mm/s", 1),
    "N": (1.0, "N", 1),
    "1": (1.0, "", 3),
}


def check_value(value: float | None, unit: str, bound: str = "") -> str:
    """A check's measured value or limit in friendly units (``2.31 mm``), with ``<=``/``>=`` for
    a limit given its bound; ``–`` when missing."""
    if value is None or not math.isfinite(value):
        return "–"
    factor, shown, digits = _CHECK_UNITS.get(unit, (1.0, unit, 3))
    sign = {"max": "<= ", "min": ">= ", "tolerance": "± "}.get(bound, "")
    return f"{sign}{value * factor:.{digits}f} {shown}".rstrip()


def signed(value: float | None, digits: int = 2) -> str:
    """``+0.42`` or a dash (E_n)."""
    if value is None or not math.isfinite(value):
        return DASH
    return f"{value:+.{digits}f}"


def budget(contributions: dict[str, float], digits: int = 2) -> str:
    """``length C 1.20 N, torque constant 0.90 N, ...``: each source's share, largest first."""
    return ", ".join(f"{name} {u:.{digits}f} N" for name, u in contributions.items()) or DASH


def torque_bounds(bounds: Sequence[str]) -> str:
    """``command (5 of 5 repeats)``: what bounded the torque, counted over repeats."""
    if not bounds:
        return DASH
    counted = {b: list(bounds).count(b) for b in dict.fromkeys(bounds)}
    return ", ".join(f"{b} ({n} of {len(bounds)} repeats)" for b, n in counted.items())

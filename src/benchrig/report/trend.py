"""Across runs of one protocol: each configuration's measured and predicted force in time order."""

from __future__ import annotations

from collections.abc import Sequence

from benchrig.report.results import RunReport, Trend, TrendPoint


def _point(run: RunReport, name: str) -> TrendPoint | None:
    """The configuration ``name`` of one run as a trend point (None: the run lacks it)."""
    config = next((c for c in run.configurations if c.name == name), None)
    if config is None:
        return None
    return TrendPoint(
        run_label=run.label,
        start_ns=run.start_ns,
        verdict=config.verdict,
        measured_n=config.measured.mean,
        half_width_n=config.measured.half_width,
        predicted_n=config.predicted.mean,
        relative_error=config.relative_error,
    )


def _trend(protocol: str, group: Sequence[RunReport]) -> Trend:
    """The runs of one protocol by start time (then label), configurations in the order they
    first appear."""
    ordered = sorted(group, key=lambda r: (r.start_ns or 0, r.label))
    names = list(dict.fromkeys(c.name for run in ordered for c in run.configurations))
    series = []
    for name in names:
        points = (_point(run, name) for run in ordered)
        series.append((name, tuple(p for p in points if p is not None)))
    return Trend(protocol, tuple(r.label for r in ordered), tuple(series))


def trends(runs: Sequence[RunReport]) -> tuple[Trend, ...]:
    """One trend per protocol that has two or more runs."""
    by_protocol: dict[str, list[RunReport]] = {}
    for run in runs:
        by_protocol.setdefault(run.protocol, []).append(run)
    return tuple(
        _trend(protocol, group)
        for protocol, group in sorted(by_protocol.items())
        if len(group) >= 2
    )

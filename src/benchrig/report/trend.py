"""Across runs of one protocol: each configuration's measured and predicted force in time order."""

from __future__ import annotations

from collections.abc import Sequence

from benchrig.report.results import RunReport, Trend, TrendPoint


def trends(runs: Sequence[RunReport]) -> tuple[Trend, ...]:
    """One trend per protocol that has two or more runs, runs ordered by start time (then
    label), configurations in the order they first appear."""
    by_protocol: dict[str, list[RunReport]] = {}
    for run in runs:
        by_protocol.setdefault(run.protocol, []).append(run)
    out = []
    for protocol in sorted(by_protocol):
        group = by_protocol[protocol]
        if len(group) < 2:
            continue
        ordered = sorted(group, key=lambda r: (r.start_ns or 0, r.label))
        names: list[str] = []
        for run in ordered:
            names.extend(c.name for c in run.configurations if c.name not in names)
        series = []
        for name in names:
            points = []
            for run in ordered:
                config = next((c for c in run.configurations if c.name == name), None)
                if config is None:
                    continue
                points.append(
                    TrendPoint(
                        run_label=run.label,
                        start_ns=run.start_ns,
                        verdict=config.verdict,
                        measured_n=config.measured.mean,
                        half_width_n=config.measured.half_width,
                        predicted_n=config.predicted.mean,
                        relative_error=config.relative_error,
                    )
                )
            series.append((name, tuple(points)))
        out.append(Trend(protocol, tuple(r.label for r in ordered), tuple(series)))
    return tuple(out)

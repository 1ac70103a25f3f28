"""The Markdown summary (``report.md``): outcome, one table per run, ratios, warnings, trends.

Every string that comes from a protocol or a log is escaped: Markdown punctuation is
backslash-escaped and ``<``, ``>``, ``&`` become entities, so a hostile configuration name can
neither break a table nor inject HTML into a renderer that allows it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from benchrig.report import text
from benchrig.report.results import ConfigurationResult, RatioRow, Report, RunReport, Trend

_CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")
_MD_INLINE = re.compile(r"([\\`*_\[\]|~$])")
_MD_LEADING_MARK = re.compile(r"^(?=[#+\-=!])")
_MD_LEADING_NUMBER = re.compile(r"^(\d+)(?=[.)])")


def md(value: object) -> str:
    """A string from a protocol or a log made safe inside Markdown text and table cells: one
    line, emphasis/link/table/code punctuation escaped, HTML characters as entities, and a
    leading heading or list marker neutralised."""
    raw = _CONTROL.sub("\ufffd", " ".join(str(value).split()))
    raw = raw.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    raw = _MD_INLINE.sub(r"\\\1", raw)
    raw = _MD_LEADING_MARK.sub("\\\\", raw, count=1)
    return _MD_LEADING_NUMBER.sub(r"\1\\", raw, count=1)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines.extend("| " + " | ".join(row) + " |" for row in rows)
    return lines


_CONFIG_HEADER = (
    "configuration",
    "verdict",
    "n",
    "measured (95 % CI)",
    "U_m",
    "predicted",
    "U_p",
    "E_n",
    "model only",
    "difference",
    "rel. error",
    "allowed",
)
_RATIO_HEADER = (
    "configuration",
    "measured",
    "predicted",
    "predicted, other end",
    "model only",
    "published",
    "published force",
)


def _heading(run: RunReport) -> list[str]:
    where = f" ({run.rig_kind})"
    return [
        f"## {md(run.label)}: {run.outcome.word}",
        "",
        f"- protocol {md(run.protocol)} on rig {md(run.rig)}" + where,
        f"- log {md(run.log_name)}, sha256 `{run.sha256}`",
        f"- started {text.iso_utc(run.start_ns)}, {run.duration_s:.1f} s; run "
        f"{md(run.run_outcome)}: {md(run.run_reason)}",
        *([f"- {md(run.rig_calibration.words())}"] if run.rig_calibration else []),
        "",
    ]


def _config_row(c: ConfigurationResult) -> list[str]:
    p, m = c.comparison.prediction, c.comparison.measurement
    return [
        md(c.title),
        f"**{c.verdict.value}**",
        str(c.measured.n),
        text.interval(c.measured),
        text.force(m.U_n if m else None, 2),
        text.force(c.predicted.mean),
        text.force(p.U_n if p else None, 2),
        text.signed(c.comparison.en),
        text.force(c.model_only_n),
        text.signed_force(c.difference_n),
        text.percent(c.relative_error),
        text.force(c.allowed_n),
    ]


def _budgets(run: RunReport) -> list[str]:
    """Each prediction's uncertainty budget (u_p by source, largest first), the measurement's,
    and what bounded the torque."""
    lines = ["", "Uncertainties (standard, u; expanded U = k u):", ""]
    for c in run.configurations:
        p, m = c.comparison.prediction, c.comparison.measurement
        if p is not None:
            lines.append(
                f"- {md(c.title)}: u_p = {p.u_n:.2f} N ({md(p.method)}, k = {p.k:g}): "
                f"{md(text.budget(p.contributions))}"
            )
        if m is not None:
            lines.append(
                f"- {md(c.title)}: u_m = {m.u_n:.2f} N (k = {m.k:.2f}): "
                f"{md(text.budget(m.contributions))}"
            )
        bounds = [r.torque_bound.bound_by for r in c.repeats if r.torque_bound is not None]
        if bounds:
            lines.append(f"- {md(c.title)}: torque bound by {text.torque_bounds(bounds)}")
    if run.budget:
        lines += ["", "The rig's budget: " + md("; ".join(run.budget))]
    return lines


def _published(r: RatioRow) -> str:
    force = text.force(r.published_force_n, 0)
    if r.published_uncertainty_n is None:
        return md(force)
    return md(f"{force} ± {r.published_uncertainty_n:g} N")


def _ratio_row(r: RatioRow) -> list[str]:
    return [
        md(r.configuration),
        text.ratio_text(r.measured),
        text.ratio_text(r.predicted),
        text.ratio_text(r.predicted_other_end),
        text.ratio_text(r.model_only),
        text.ratio_text(r.published),
        _published(r),
    ]


def _ratios(run: RunReport) -> list[str]:
    pulls = any(check.name == "force" for c in run.configurations for check in c.checks)
    if not run.ratios or not pulls:
        return []
    lines = [
        "",
        f"Ratios to the baseline configuration “{md(run.baseline or '')}” (informational; "
        "± standard uncertainty, the predicted ones propagated jointly):",
        "",
        *_table(_RATIO_HEADER, [_ratio_row(r) for r in run.ratios]),
    ]
    if run.ordering is not None:
        lines += ["", md(run.ordering.words)]
    return lines


def _checks(run: RunReport) -> list[str]:
    """Every walking check in words (the pull test's is its expectation line)."""
    rows = [
        f"- {md(c.title)} {md(check.name)}: **{check.verdict.value}**: {md(check.detail)}"
        for c in run.configurations
        for check in c.checks
        if check.name != "force"
    ]
    return ["", "Checks:", "", *rows] if rows else []


def _run(run: RunReport) -> list[str]:
    lines = _heading(run)
    lines += _table(_CONFIG_HEADER, [_config_row(c) for c in run.configurations])
    lines += ["", "Expectations:", ""]
    lines += [
        f"- {md(c.title)}: **{c.verdict.value}**: {md(c.expectation)}: {md(c.finding)}"
        for c in run.configurations
    ]
    lines += _checks(run)
    lines += _budgets(run)
    lines += _ratios(run)
    notes = [*run.integrity, *run.warnings]
    if notes:
        lines += ["", "Warnings:", ""]
        lines += [f"- {md(note)}" for note in notes]
    return [*lines, ""]


def _trend(trend: Trend) -> list[str]:
    lines = [f"## Trend of {md(trend.protocol)} over {len(trend.run_labels)} runs", ""]
    rows = []
    for name, points in trend.series:
        for p in points:
            rows.append(
                [
                    md(name),
                    md(p.run_label),
                    text.iso_utc(p.start_ns),
                    f"**{p.verdict.value}**",
                    md(
                        text.force(p.measured_n)
                        if p.half_width_n is None
                        else f"{p.measured_n:.1f} ± {p.half_width_n:.1f} N"
                    ),
                    text.force(p.predicted_n),
                    text.percent(p.relative_error),
                ]
            )
    lines += _table(
        ["configuration", "run", "started", "verdict", "measured", "predicted", "rel. error"], rows
    )
    return [*lines, ""]


def render_markdown(report: Report) -> bytes:
    """``report.md`` as UTF-8 bytes."""
    runs = report.runs
    lines = [
        f"# benchrig report: {report.outcome.word}",
        "",
        f"{len(runs)} run{'s' if len(runs) != 1 else ''}; exit code {report.exit_code}. "
        "Measured F_x at the scale against F = J^-T(q) τ from the reported motor states; "
        "walks against the planned foot path and the paper's dragging criteria."
        + (
            " Nothing was judged: NOT JUDGED is no pass."
            if report.outcome.word == "NOT JUDGED"
            else ""
        ),
        "",
    ]
    for run in runs:
        lines += _run(run)
    for trend in report.trends:
        lines += _trend(trend)
    return ("\n".join(lines).rstrip("\n") + "\n").encode("utf-8")

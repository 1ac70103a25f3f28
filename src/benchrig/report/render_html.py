"""The self-contained HTML page (``report.html``): tables, expectations in words, plots.

No script and no external resource: plots are SVG images inlined as ``data:`` URIs (an SVG
image cannot run script), styles are inline, and a Content-Security-Policy forbids anything
else. Every string from a protocol or a log goes through ``html_build`` and is escaped.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence

from benchrig import __version__
from benchrig.report import text
from benchrig.report.figures import Figure, FigureMaker, shows_comparison
from benchrig.report.html_build import Html, el, join
from benchrig.report.results import (
    SCHEMA_VERSION,
    ConfigurationResult,
    Report,
    RunReport,
    Trend,
)
from benchrig.report.verdict import Verdict
from benchrig.report.walking_figures import walking_figures

CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

STYLE = """
body{font-family:"DejaVu Sans",Verdana,sans-serif;margin:1.5em auto;max-width:1200px;
color:#1f2328;padding:0 1em;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em}h2{margin-top:2em;border-bottom:2px solid #d0d7de}
h3{margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #d0d7de;padding:.25em .6em;text-align:left;vertical-align:top}
td.num,th.num{text-align:right;font-variant-numeric:tabular-nums}
th{background:#f6f8fa}
.badge{display:inline-block;padding:.05em .5em;border-radius:.3em;color:#fff;font-weight:bold;
font-size:.85em}
.PASS,.pass{background:#1a7f37}.MARGINAL{background:#b7791f}.FAIL,.fail{background:#cf222e}
.SKIPPED,.not_judged{background:#6e7781}.ABORTED,.aborted{background:#8250df}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eaeef2}
figcaption{font-size:.85em;color:#57606a}
.warnings li{color:#9a6700}.muted{color:#57606a;font-size:.85em}
ul.expectations li{margin:.3em 0}
code{font-size:.85em}
"""


def _badge(value: str, label: str | None = None) -> Html:
    return el("span", label or value, class_=f"badge {value}")


def _num(value: str) -> Html:
    return el("td", value, class_="num")


def _table(header: Sequence[str], rows: Sequence[Sequence[Html]], **attrs: object) -> Html:
    """A table of a header row and rows of ready ``td`` cells."""
    head = el("tr", [el("th", h) for h in header])
    body = [el("tr", row) for row in rows]
    return el("table", el("thead", head), el("tbody", body), **attrs)


def _figure(figure: Figure | None, **attrs: object) -> Html | None:
    if figure is None:
        return None
    uri = "data:image/svg+xml;base64," + base64.b64encode(figure.svg).decode("ascii")
    return el(
        "figure",
        el("img", src=uri, alt=figure.alt),
        el("figcaption", figure.title),
        **attrs,
    )


def _facts(run: RunReport) -> Html:
    rows: list[tuple[str, str]] = [
        ("protocol", run.protocol),
        ("rig", f"{run.rig} ({run.rig_kind})"),
        ("log", run.log_name),
        ("log sha256", run.sha256),
        ("started", text.iso_utc(run.start_ns)),
        ("duration", f"{run.duration_s:.1f} s"),
        ("run outcome", run.run_outcome),
        ("why it ended", run.run_reason),
        ("software", " ".join(v for v in (run.software_version, run.git_describe) if v) or "–"),
        ("baseline", run.baseline or "–"),
        ("marginal band", f"{run.marginal_band * 100:g} % of the tolerance"),
        ("uncertainty budget", "; ".join(run.budget) or "–"),
        ("rig calibration", run.rig_calibration.words() if run.rig_calibration else "–"),
    ]
    return el(
        "table",
        el("tbody", [el("tr", el("th", k), el("td", v)) for k, v in rows]),
        class_="facts",
    )


def _results(run: RunReport, index: int) -> Html:
    rows = []
    for c in run.configurations:
        p, m = c.comparison.prediction, c.comparison.measurement
        rows.append(
            [
                el("td", c.title),
                el("td", _badge(c.verdict.value)),
                _num(str(c.measured.n)),
                _num(text.interval(c.measured)),
                _num(text.force(c.measured.sd, 2)),
                _num(text.force(m.U_n if m else None, 2)),
                _num(text.force(c.predicted.mean)),
                _num(text.force(p.U_n if p else None, 2)),
                _num(text.signed(c.comparison.en)),
                _num(text.force(c.model_only_n)),
                _num(text.force(c.live_n)),
                _num(text.signed_force(c.difference_n)),
                _num(text.percent(c.relative_error)),
                _num(text.force(c.allowed_n)),
                _num(
                    text.force(c.published_force_n, 0)
                    + (
                        f" ± {c.published_uncertainty_n:g} N"
                        if c.published_uncertainty_n is not None and c.published_force_n
                        else ""
                    )
                ),
            ]
        )
    header = [
        "configuration",
        "verdict",
        "n",
        "measured (95 % CI)",
        "sd",
        "U_m",
        "predicted",
        "U_p",
        "E_n",
        "model only",
        "live prediction",
        "difference",
        "rel. error",
        "allowed",
        "published",
    ]
    return _table(header, rows, class_="results", id=f"results-{index}")


def _expectations(run: RunReport) -> Html:
    items = [
        el(
            "li",
            _badge(c.verdict.value),
            " ",
            el("strong", c.title),
            ": ",
            c.expectation,
            ": ",
            el("span", c.finding, class_="finding"),
        )
        for c in run.configurations
    ]
    checks = [
        el(
            "li",
            _badge(check.verdict.value),
            " ",
            el("strong", c.title),
            " ",
            el("code", check.name),
            ": ",
            el("span", check.detail, class_="finding"),
        )
        for c in run.configurations
        for check in c.checks
        if check.name != "force"
    ]
    return el("ul", items, checks, class_="expectations")


def _checks(config: ConfigurationResult) -> Html | None:
    """The configuration's checks as a table (report.json ``checks``)."""
    if not config.checks:
        return None
    rows = [
        [
            el("td", el("code", c.name)),
            el("td", _badge(c.verdict.value)),
            _num(text.check_value(c.measured, c.unit)),
            _num(text.check_value(c.limit, c.unit, c.bound)),
            el("td", c.detail),
        ]
        for c in config.checks
    ]
    return _table(["check", "verdict", "measured", "limit", "what"], rows, class_="checks")


def _ratios(run: RunReport) -> Html | None:
    if not run.ratios:
        return None
    rows = [
        [
            el("td", r.configuration),
            _num(text.ratio_text(r.measured)),
            _num(text.ratio_text(r.predicted)),
            _num(text.ratio_text(r.predicted_other_end)),
            _num(text.ratio_text(r.model_only)),
            _num(text.ratio_text(r.published)),
            _num(
                text.force(r.published_force_n, 0)
                + (f" ± {r.published_uncertainty_n:g} N" if r.published_uncertainty_n else "")
            ),
        ]
        for r in run.ratios
    ]
    return join(
        el("h3", "Ratios to the baseline configuration ", el("em", run.baseline or "")),
        el(
            "p",
            "Informational, not judged: each configuration's force over the baseline's, ± the "
            "standard uncertainty: measured from each mean's u_m (independent); predicted at "
            "the stance end the protocol chose (from the motor states) and at its other end "
            "(planned), both propagated jointly through the model (a torque-constant error "
            "common to both motors cancels); published values from the protocol.",
            class_="muted",
        ),
        _table(
            [
                "configuration",
                "measured",
                "predicted",
                "predicted, other end",
                "model only",
                "published ratio",
                "published force",
            ],
            rows,
            class_="ratios",
        ),
        el("p", run.ordering.words, class_="ordering") if run.ordering else None,
    )


def _budget(config: ConfigurationResult) -> Html | None:
    """u_p and u_m by source, largest first: what limits the comparison."""
    p, m = config.comparison.prediction, config.comparison.measurement
    rows: list[list[Html]] = []
    if p is not None:
        total = f"u_p ({p.method}); U_p = {p.k:g} u_p = {p.U_n:.2f} N"
        rows += _budget_rows("prediction", p.contributions, total, p.u_n)
    if m is not None:
        total = f"u_m; U_m = {m.k:.2f} u_m = {m.U_n:.2f} N"
        rows += _budget_rows("measurement", m.contributions, total, m.u_n)
    if not rows:
        return None
    return _table(["side", "source", "standard uncertainty"], rows, class_="budget")


def _budget_rows(
    side: str, contributions: dict[str, float], total: str, u_n: float
) -> list[list[Html]]:
    rows = [
        [el("td", side), el("td", name), _num(text.force(u, 3))]
        for name, u in contributions.items()
    ]
    rows.append([el("td", el("strong", side)), el("td", total), _num(text.force(u_n, 3))])
    return rows


def _cross_check(run: RunReport) -> Html:
    rows = []
    for c in run.configurations:
        check = c.cross_check
        agrees = {True: "agrees", False: "DIFFERS", None: "nothing to compare"}[check.agrees]
        rows.append(
            [
                el("td", c.title),
                _num(str(check.samples)),
                _num(text.force(check.max_abs_difference_n, 3)),
                _num(text.force(check.limit_n, 3)),
                el("td", agrees),
            ]
        )
    return join(
        el("h3", "Cross-check with the live prediction"),
        el(
            "p",
            "The prediction recomputed here from the logged motor states at each scale sample, "
            "against the /model/prediction the runner logged at that sample.",
            class_="muted",
        ),
        _table(
            ["configuration", "samples", "largest difference", "limit", "result"],
            rows,
            class_="crosscheck",
        ),
    )


def _repeats(config: ConfigurationResult) -> Html:
    rows = []
    for r in config.repeats:
        rows.append(
            [
                _num(text.repeat_text(r.repeat)),
                el("td", "yes" if r.complete else "no"),
                _num(str(len(r.samples_n))),
                el("td", ", ".join(f"{v:.2f}" for v in r.samples_n) or "–"),
                _num(text.force(r.measured_n, 2)),
                _num(text.force(r.predicted_scale_n, 2)),
                _num(text.force(r.predicted_fx_n, 2)),
                _num(text.force(r.model_only_scale_n, 2)),
                _num(text.force(r.live_scale_n, 2)),
                _num(str(r.motor_states)),
                el("td", r.torque_bound.text() if r.torque_bound else "–"),
            ]
        )
    return _table(
        [
            "repeat",
            "complete",
            "samples",
            "scale samples (N)",
            "measured",
            "predicted",
            "predicted F_x",
            "model only",
            "live prediction",
            "motor states",
            "torque bound by",
        ],
        rows,
        class_="repeats",
    )


def _configuration(run: RunReport, config: ConfigurationResult, maker: FigureMaker) -> Html:
    lengths = ", ".join(f"{k} {v * 100:g} cm" for k, v in config.lengths.as_dict().items())
    return el(
        "section",
        el("h3", "Configuration ", el("em", config.title), " ", _badge(config.verdict.value)),
        el("p", f"Preset {config.preset or '–'}: {lengths}.", class_="muted"),
        el("p", config.expectation, ": ", config.finding, class_="expectation"),
        _checks(config),
        _budget(config),
        _repeats(config) if config.repeats else None,
        _figure(maker.ramps(run, config), class_="ramps"),
        _figure(maker.force_map(config), class_="forcemap"),
        [_figure(f, class_="walk") for f in walking_figures(config)],
        class_="configuration",
    )


def _run(run: RunReport, index: int, maker: FigureMaker) -> Html:
    notes = [*run.integrity, *run.warnings]
    pulls = shows_comparison(run)
    return el(
        "section",
        el("h2", run.label, " ", _badge(run.outcome.value, run.outcome.word)),
        _facts(run),
        el("ul", [el("li", n) for n in notes], class_="warnings") if notes else None,
        el("h3", "Results"),
        _results(run, index),
        el(
            "p",
            "measured: the mean over repeats of each repeat's kept scale samples, ± the 95 % "
            "Student-t interval; U_m its expanded uncertainty (repeat scatter, the scale's "
            "display step and accuracy); predicted: F = J^-T(q) τ from the motor states "
            "reported in the sampled windows, less the rig's stated joint friction (what is "
            "judged), U_p its expanded uncertainty propagated through the model; E_n = "
            "(measured − predicted) / √(U_m² + U_p²); allowed: the largest difference the "
            "rule accepts; model only: the commanded current at the planned pose; live "
            "prediction: what the runner logged on /model/prediction.",
            class_="muted",
        ),
        _expectations(run),
        _figure(maker.comparison(run), class_="comparison") if pulls else None,
        _ratios(run) if pulls else None,
        _cross_check(run) if pulls else None,
        [_configuration(run, c, maker) for c in run.configurations],
        class_="run",
        id=f"run-{index}",
    )


def _trend(trend: Trend, maker: FigureMaker) -> Html:
    rows = []
    for name, points in trend.series:
        for p in points:
            measured = (
                text.force(p.measured_n)
                if p.half_width_n is None or p.measured_n is None
                else f"{p.measured_n:.1f} ± {p.half_width_n:.1f} N"
            )
            rows.append(
                [
                    el("td", name),
                    el("td", p.run_label),
                    el("td", text.iso_utc(p.start_ns)),
                    el("td", _badge(p.verdict.value)),
                    _num(measured),
                    _num(text.force(p.predicted_n)),
                    _num(text.percent(p.relative_error)),
                ]
            )
    return el(
        "section",
        el("h2", "Trend of ", el("em", trend.protocol), f" over {len(trend.run_labels)} runs"),
        _table(
            ["configuration", "run", "started", "verdict", "measured", "predicted", "rel. error"],
            rows,
            class_="trend",
        ),
        _figure(maker.trend(trend), class_="trendplot"),
        class_="trend",
    )


def _summary(report: Report) -> Html:
    counts = {v: sum(run.count(v) for run in report.runs) for v in Verdict}
    parts = [f"{counts[v]} {v.value}" for v in Verdict if counts[v]]
    return el(
        "p",
        _badge(report.outcome.value, report.outcome.word),
        f" {len(report.runs)} run{'s' if len(report.runs) != 1 else ''}: ",
        ", ".join(parts) or "no configurations",
        f"; exit code {report.exit_code}.",
        class_="summary",
    )


def render_html(report: Report, maker: FigureMaker | None = None) -> bytes:
    """``report.html`` as UTF-8 bytes."""
    maker = maker or FigureMaker()
    protocols = sorted({run.protocol for run in report.runs})
    title = f"benchrig report: {', '.join(protocols)}: {report.outcome.value}"
    head = el(
        "head",
        el("meta", charset="utf-8"),
        el("meta", http_equiv="Content-Security-Policy", content=CSP),
        el("meta", name="viewport", content="width=device-width, initial-scale=1"),
        el("link", rel="icon", href="data:,"),
        el("title", title),
        el("style", Html(STYLE)),
    )
    body = el(
        "body",
        el("h1", "benchrig report"),
        _summary(report),
        el(
            "p",
            "Measured F_x at the crane scale against the model's F = J",
            el("sup", "−T"),
            "(q) τ, q from the reported motor positions through the rig calibration and τ from "
            "the reported currents and torque constants. Verdicts on the normalised error E_n or "
            "the protocol's tolerances, as it says; rebuilt from the log alone with ",
            el("code", "benchrig report LOG"),
            ".",
            class_="muted",
        ),
        [_run(run, i + 1, maker) for i, run in enumerate(report.runs)],
        [_trend(trend, maker) for trend in report.trends],
        el(
            "footer",
            el(
                "p",
                f"benchrig {__version__}, report schema {SCHEMA_VERSION}.",
                class_="muted",
            ),
        ),
    )
    page = "<!DOCTYPE html>\n" + el("html", head, body, lang="en") + "\n"
    return page.encode("utf-8")

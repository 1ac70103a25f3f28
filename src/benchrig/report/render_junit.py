"""JUnit XML (``report.junit.xml``): one test suite per run, one test case per expectation.

Test-case names are the rule without this run's numbers (so CI systems track the same test
across runs); the numbers are in the failure message and ``system-out``. FAIL is a
``<failure>``, ABORTED an ``<error>``, SKIPPED ``<skipped>``; MARGINAL passes and says so.
Only what the protocol asks is a test case: a configuration with no check has none.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from benchrig.report.checks import Check
from benchrig.report.results import ConfigurationResult, Report, RunReport
from benchrig.report.text import budget, iso_utc
from benchrig.report.verdict import Verdict

#: Characters XML 1.0 cannot hold at all (ElementTree would write them and break the file).
_INVALID_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


def _clean(value: object) -> str:
    return _INVALID_XML.sub("\ufffd", str(value))


def _seconds(value: float) -> str:
    return f"{max(value, 0.0):.3f}"


def _classname(run: RunReport, config: ConfigurationResult) -> str:
    return _clean(f"benchrig.{run.protocol}.{config.title}")


def _case(suite: ET.Element, run: RunReport, config: ConfigurationResult, check: Check) -> None:
    rule = config.judged_by.rule_text() if check.name == "force" else check.rule
    case = ET.SubElement(
        suite,
        "testcase",
        {
            "classname": _classname(run, config),
            "name": _clean(f"{config.title}: {rule}"),
            "time": _seconds(config.duration_s),
        },
    )
    if check.name == "force":
        words = _clean(f"{check.verdict.value}: {config.expectation}: {config.finding}")
    else:
        words = _clean(f"{check.verdict.value}: {check.name}: {check.detail}")
    if check.verdict is Verdict.FAIL:
        failure = ET.SubElement(case, "failure", {"message": words, "type": "FAIL"})
        failure.text = words
    elif check.verdict is Verdict.ABORTED:
        error = ET.SubElement(case, "error", {"message": words, "type": "ABORTED"})
        error.text = words
    elif check.verdict is Verdict.SKIPPED:
        ET.SubElement(case, "skipped", {"message": words})
    out = ET.SubElement(case, "system-out")
    out.text = "\n".join([words, *_budget_lines(config)])


def _budget_lines(config: ConfigurationResult) -> list[str]:
    """Both uncertainties and each source's share, largest first."""
    lines = []
    p, m = config.comparison.prediction, config.comparison.measurement
    if p is not None:
        lines.append(
            f"u_p = {p.u_n:.3f} N ({p.method}, U_p = {p.U_n:.3f} N): {budget(p.contributions)}"
        )
    if m is not None:
        lines.append(f"u_m = {m.u_n:.3f} N (U_m = {m.U_n:.3f} N): {budget(m.contributions)}")
    if config.comparison.en is not None:
        lines.append(f"E_n = {config.comparison.en:+.3f}")
    return [_clean(line) for line in lines]


def _suite(root: ET.Element, run: RunReport) -> dict[str, int]:
    configs = run.configurations
    checks = [c for config in configs for c in config.checks]
    counts = {
        "tests": len(checks),
        "failures": sum(c.verdict is Verdict.FAIL for c in checks),
        "errors": sum(c.verdict is Verdict.ABORTED for c in checks),
        "skipped": sum(c.verdict is Verdict.SKIPPED for c in checks),
    }
    suite = ET.SubElement(
        root,
        "testsuite",
        {
            "name": _clean(f"{run.protocol} ({run.label})"),
            **{k: str(v) for k, v in counts.items()},
            "time": _seconds(run.duration_s),
            "timestamp": iso_utc(run.start_ns).removesuffix("Z") if run.start_ns else "",
        },
    )
    properties = ET.SubElement(suite, "properties")
    for name, value in (
        ("log", run.log_name),
        ("log_sha256", run.sha256),
        ("rig", run.rig),
        ("simulated", "true" if run.simulated else "false"),
        ("rehearsal", "true" if run.rehearsal else "false"),
        ("run_outcome", run.run_outcome),
        ("run_reason", run.run_reason),
        ("outcome", run.outcome.value),
    ):
        ET.SubElement(properties, "property", {"name": name, "value": _clean(value)})
    for config in configs:
        for check in config.checks:
            _case(suite, run, config, check)
    if run.warnings or run.integrity:
        err = ET.SubElement(suite, "system-err")
        err.text = _clean("\n".join([*run.integrity, *run.warnings]))
    return counts


def render_junit(report: Report) -> bytes:
    """``report.junit.xml`` as UTF-8 bytes with an XML declaration."""
    root = ET.Element("testsuites", {"name": "benchrig report"})
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    for run in report.runs:
        for key, value in _suite(root, run).items():
            totals[key] += value
    for key, value in totals.items():
        root.set(key, str(value))
    root.set("time", _seconds(sum(run.duration_s for run in report.runs)))
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")

"""The HTML report opened in headless Chromium: tables and plots render, no console errors.

Chromium runs with the flags the machine needs offline and is driven over the DevTools
protocol on a pipe (see report_cdp.py). Skipped only when no Chromium binary exists.
"""

from __future__ import annotations

import pytest
from report_cdp import Browser, find_chromium
from report_synth import HOSTILE_CONFIG, HOSTILE_PROTOCOL, plan_protocol, protocol_text, write_log

from benchrig.report import build_report, write_report

CHROMIUM = find_chromium()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium binary (Debian: apt-get install -y chromium)"
)

PAGE_FACTS = """(() => {
  const box = (e) => e.getBoundingClientRect();
  const visible = (e) => box(e).width > 0 && box(e).height > 0;
  return {
    title: document.title,
    scripts: document.scripts.length,
    resultRows: [...document.querySelectorAll("table.results tbody tr")].length,
    tables: [...document.querySelectorAll("table")].map(visible),
    images: [...document.images].map((i) => ({
      ok: i.complete && i.naturalWidth > 0 && i.naturalHeight > 0,
      width: Math.round(box(i).width),
      kind: i.closest("figure") ? i.closest("figure").className : "",
    })),
    text: document.body.innerText,
  };
})()"""


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    assert CHROMIUM is not None
    session = Browser(CHROMIUM, tmp_path_factory.mktemp("chromium-profile"))
    yield session
    session.close()


def _check(browser, html_path, configurations, runs=1, trends=0):
    browser.open(html_path)
    facts = browser.evaluate(PAGE_FACTS)
    assert browser.problems() == []
    assert facts["scripts"] == 0
    assert facts["resultRows"] == configurations
    assert facts["tables"] and all(facts["tables"])
    kinds = [image["kind"] for image in facts["images"]]
    assert kinds.count("comparison") == runs
    assert kinds.count("forcemap") == configurations
    assert kinds.count("ramps") == configurations
    assert kinds.count("trendplot") == trends
    for image in facts["images"]:
        assert image["ok"], image
        assert image["width"] > 200, image
    return facts


def test_fixture_report_renders_without_errors(browser, fixture_logs, tmp_path):
    report = build_report([fixture_logs["weak"], fixture_logs["pass"]])  # two runs: a trend
    paths = write_report(report, tmp_path)
    facts = _check(browser, paths.html, configurations=4, runs=2, trends=1)
    assert facts["title"] == "benchrig report: quick_pull: fail"
    assert "FAIL" in facts["text"] and "PASS" in facts["text"]
    assert "Trend of quick_pull over 2 runs" in facts["text"]


def test_hostile_names_render_as_text(browser, tmp_path):
    synth = plan_protocol(
        tmp_path,
        protocol_text(
            [("baseline", "baseline"), (HOSTILE_CONFIG, "elongated-N")],
            repeats=2,
            protocol=HOSTILE_PROTOCOL,
        ),
    )
    for name in ("baseline", HOSTILE_CONFIG):
        p = synth.predicted_scale_n(name)
        synth.samples.update({(name, r): [p, p] for r in range(2)})
    paths = write_report(build_report([write_log(tmp_path / "h.mcap", synth)]), tmp_path / "r")
    facts = _check(browser, paths.html, configurations=2)
    assert HOSTILE_PROTOCOL in facts["text"]
    assert "<img src=x onerror=alert(1)>" in facts["text"]


def test_the_harness_sees_console_errors(browser, tmp_path):
    """A page that logs an error and throws must be caught (else the checks above prove
    nothing)."""
    page = tmp_path / "bad.html"
    page.write_text(
        "<!DOCTYPE html><html><body><script>console.error('boom');"
        "throw new Error('thrown')</script></body></html>",
        encoding="utf-8",
    )
    browser.open(page)
    browser.evaluate("1")
    problems = browser.problems()
    assert any("boom" in p for p in problems)
    assert any("thrown" in p for p in problems)

"""The written report: four files, byte-identical when rebuilt, JSON/JUnit/Markdown content,
and every string from a protocol or a log escaped (a hostile protocol and configuration)."""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from html.parser import HTMLParser

import pytest
from report_synth import HOSTILE_CONFIG, HOSTILE_PROTOCOL, plan_protocol, protocol_text, write_log

from benchrig.report import SCHEMA_VERSION, build_report, report_for_run, write_report

FILES = ("report.html", "report.md", "report.json", "report.junit.xml")


def _read_all(folder):
    return {name: (folder / name).read_bytes() for name in FILES}


def test_report_rebuilt_from_the_log_is_byte_identical(fixture_logs, tmp_path):
    """``benchrig run`` writes the report next to the log; ``benchrig report`` rebuilds it."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    log = shutil.copyfile(fixture_logs["weak"], run_dir / "run.mcap")
    first = report_for_run(log, run_dir)
    before = _read_all(run_dir)
    again = write_report(build_report([log]), tmp_path / "again")
    assert _read_all(again.folder) == before
    assert sorted(p.name for p in run_dir.iterdir()) == sorted(["run.mcap", *FILES])  # no temps
    assert first.exit_code == 1 and first.paths.html == run_dir / "report.html"


def test_report_rebuilt_in_another_process_is_byte_identical(fixture_logs, tmp_path):
    """The end-of-run report and `benchrig report` run in different processes (another hash
    seed, fresh matplotlib state): same bytes."""
    log = shutil.copyfile(fixture_logs["pass"], tmp_path / "run.mcap")
    report_for_run(log, tmp_path / "in-process")
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    done = subprocess.run(
        [sys.executable, "-m", "benchrig", "report", str(log), "--out", str(tmp_path / "cli")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert _read_all(tmp_path / "cli") == _read_all(tmp_path / "in-process")


def test_json_report(fixture_logs, tmp_path):
    paths = write_report(build_report([fixture_logs["pass"], fixture_logs["silent"]]), tmp_path)

    def no_constants(name):
        raise AssertionError(f"{name} in report.json")

    data = json.loads(paths.json.read_text(encoding="utf-8"), parse_constant=no_constants)
    assert data["schema_version"] == SCHEMA_VERSION
    assert data["outcome"] == "aborted" and data["exit_code"] == 1
    passing, aborted = data["runs"]
    assert passing["outcome"] == "pass" and aborted["outcome"] == "aborted"
    assert aborted["run_outcome"] == "aborted"
    assert [c["verdict"] for c in aborted["configurations"]] == ["ABORTED", "SKIPPED"]
    base = passing["configurations"][0]
    assert base["verdict"] == "PASS"
    assert (
        base["measured"]["n"] == 2 and base["measured"]["ci95_low_n"] < base["measured"]["mean_n"]
    )
    assert base["expectation"].startswith("F_x at the scale within max(2 N, 10 % of 25.8 N)")
    assert base["published"] == {"force_n": 58.0, "uncertainty_n": 1.0}
    assert len(base["repeats"]) == 2 and len(base["repeats"][0]["samples_n"]) == 2
    assert data["counts"] == {"PASS": 2, "MARGINAL": 0, "FAIL": 0, "SKIPPED": 1, "ABORTED": 1}


def test_junit_has_one_case_per_expectation(fixture_logs, tmp_path):
    paths = write_report(build_report([fixture_logs["weak"], fixture_logs["silent"]]), tmp_path)
    root = ET.parse(paths.junit).getroot()
    assert root.tag == "testsuites"
    assert (root.get("tests"), root.get("failures"), root.get("errors"), root.get("skipped")) == (
        "4",
        "2",
        "1",
        "1",
    )
    weak, silent = root.findall("testsuite")
    cases = weak.findall("testcase")
    assert [c.get("name") for c in cases] == [
        "baseline: F_x at the scale within max(2 N, 10 %) of the prediction",
        "elongated-N: F_x at the scale within max(2 N, 10 %) of the prediction",
    ]
    assert all(c.find("failure") is not None for c in cases)
    assert "measured 15.9" in (cases[0].find("failure").get("message") or "")
    kinds = [[child.tag for child in case] for case in silent.findall("testcase")]
    assert kinds == [["error", "system-out"], ["skipped", "system-out"]]


def test_markdown_summary(fixture_logs, tmp_path):
    paths = write_report(build_report([fixture_logs["weak"]]), tmp_path)
    text = paths.markdown.read_text(encoding="utf-8")
    assert text.startswith("# benchrig report: FAIL\n")
    assert "| baseline | **FAIL** | 2 | 15.9 ± 3.1 N |" in text
    assert "Ratios to the baseline configuration “baseline”" in text
    assert "| elongated-N | **FAIL** | 2 |" in text  # a hyphen inside a name stays as it is


class _Tags(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: set[str] = set()
        self.text: list[str] = []
        self.img_sources: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)
        if tag == "img":
            self.img_sources.append(dict(attrs)["src"])

    def handle_data(self, data):
        self.text.append(data)


@pytest.fixture(scope="module")
def hostile_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    synth = plan_protocol(
        folder,
        protocol_text(
            [("baseline", "baseline"), (HOSTILE_CONFIG, "elongated-N")],
            repeats=2,
            protocol=HOSTILE_PROTOCOL,
            published={HOSTILE_CONFIG: (106.0, 2.0)},
        ),
    )
    for name in ("baseline", HOSTILE_CONFIG):
        p = synth.predicted_scale_n(name)
        for repeat in range(2):
            synth.samples[(name, repeat)] = [p - 0.3, p + 0.1]
    log = write_log(folder / "hostile.mcap", synth)
    return write_report(build_report([log]), folder / "report")


def test_html_escapes_strings_from_the_protocol_and_the_log(hostile_report):
    page = hostile_report.html.read_text(encoding="utf-8")
    parser = _Tags()
    parser.feed(page)
    assert "script" not in parser.tags
    assert parser.tags <= {
        "html", "head", "meta", "link", "title", "style", "body", "h1", "h2", "h3", "p", "span",
        "strong", "em", "sup", "code", "table", "thead", "tbody", "tr", "th", "td", "ul", "li",
        "section", "figure", "figcaption", "img", "footer",
    }  # fmt: skip
    assert all(src.startswith("data:image/svg+xml;base64,") for src in parser.img_sources)
    for src in parser.img_sources:  # every plot is well-formed SVG despite the labels
        svg = ET.fromstring(base64.b64decode(src.removeprefix("data:image/svg+xml;base64,")))
        assert svg.tag == "{http://www.w3.org/2000/svg}svg"
        assert not svg.findall(".//{http://www.w3.org/2000/svg}script")
    text = "".join(parser.text)
    assert HOSTILE_PROTOCOL in text  # shown literally, as text
    assert "<img src=x onerror=alert(1)> &amp;" not in page
    assert "\x07" not in page  # control characters replaced
    assert "&lt;img src=x onerror=alert(1)&gt; &amp; &quot;quote&quot; &#x27;tick&#x27;" in page


def test_markdown_and_junit_escape_them_too(hostile_report):
    md = hostile_report.markdown.read_text(encoding="utf-8")
    assert "<img" not in md and "<script" not in md and "\x07" not in md
    assert (
        "&lt;img src=x onerror=alert(1)&gt; &amp; \"quote\" 'tick' \\$\\\\frac{a}{b}\\$ \\|" in md
    )
    root = ET.parse(hostile_report.junit).getroot()  # parses: control characters replaced
    names = [case.get("name") for case in root.iter("testcase")]
    assert names[1].startswith("<img src=x onerror=alert(1)> & \"quote\" 'tick' $\\frac{a}{b}$")
    data = json.loads(hostile_report.json.read_text(encoding="utf-8"))
    assert data["runs"][0]["protocol"] == HOSTILE_PROTOCOL
    assert data["runs"][0]["configurations"][1]["name"] == HOSTILE_CONFIG

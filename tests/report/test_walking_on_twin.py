"""Walks judged from their logs on the simulated rig: the drag passes and its faults fail the
checks they should, an air walk passes the paper's first and third criteria, and a protocol
that asks nothing is not judged (exit 0, no invented test case)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import open_log, schemas
from benchrig.report import Outcome, Verdict, build_report, report_for_run, to_json_dict
from benchrig.runner import RunOptions, run_plan

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"
FIVE_LB_N = 5 * 0.45359237 * 9.80665
#: What the 5 lb load on its rubber mat takes to drag while it slides (kinetic 1.1).
SLIDING_DRAG_N = 1.1 * FIVE_LB_N
CONTRACT_FIELDS = {"name", "verdict", "measured", "limit", "unit", "detail"}


def _run(
    out: Path, text: str, faults: list[str] | None = None, write: bool = False
) -> tuple[Path, dict[str, Any]]:
    """Run a protocol (YAML text) on the built-in twin rig; its log and its report.json (the
    report files written beside the log with ``write``)."""
    path = out / "protocol.yaml"
    path.write_text(text, encoding="utf-8")
    protocol, rig = load_protocol(path), load_rig(None)
    result = run_plan(
        make_plan(protocol, rig),
        protocol,
        rig,
        lambda text, action: "yes",
        RunOptions(out_dir=out, sim_faults=faults or []),
    )
    if write:
        report = report_for_run(result.log_path, result.run_dir)
        return result.log_path, json.loads(report.paths.json.read_text())
    return result.log_path, to_json_dict(build_report([result.log_path]))


def _checks(report: dict[str, Any]) -> dict[str, dict[str, Any]]:
    (config,) = report["runs"][0]["configurations"]
    return {c["name"]: c for c in config["checks"]}


def _drag_text(cycles: int) -> str:
    text = (FIXTURES / "quick_drag.yaml").read_text()
    assert "      cycles: 2\n" in text
    return text.replace("      cycles: 2\n", f"      cycles: {cycles}\n")


@pytest.fixture(scope="module")
def drag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """A two-cycle drag (run once for the module)."""
    return _run(tmp_path_factory.mktemp("drag"), _drag_text(2), write=True)


def test_the_drag_passes_with_every_check_judged_in_the_contracts_shape(drag):
    _, report = drag
    assert report["outcome"] == "pass", json.dumps(_checks(report), indent=1)
    checks = _checks(report)
    assert set(checks) == {
        "tracking_rms",
        "tracking_max",
        "stance_flatness",
        "stance_speed",
        "work_alignment.A",
        "work_alignment.D",
        "no_slip",
        "drag_force",
    }
    for check in checks.values():
        assert set(check) >= CONTRACT_FIELDS
        assert check["verdict"] in ("PASS", "MARGINAL")
        assert check["measured"] is not None and check["limit"] is not None
    assert checks["drag_force"]["unit"] == "N"
    assert checks["drag_force"]["limit"] == pytest.approx(FIVE_LB_N, abs=1e-5)
    assert checks["tracking_max"]["unit"] == "m"


def test_the_scale_reads_the_loads_sliding_friction_through_the_stances(drag):
    _, report = drag
    measured = _checks(report)["drag_force"]["measured"]
    # The settled half of a stance, through a first-order scale at 0.1 kg steps.
    assert 0.9 * SLIDING_DRAG_N < measured < 1.05 * SLIDING_DRAG_N
    assert measured > FIVE_LB_N


def test_the_log_shows_contact_the_drag_and_the_foot_gripping(drag):
    log_path, report = drag
    log = open_log(log_path)
    rail = log.table(schemas.SIM_GROUND)
    contact = rail["contact"].to_numpy(dtype=bool)
    assert contact.any() and not contact.all()  # stances and swings
    tension = rail["cable_tension_n"].to_numpy(dtype=float)
    assert np.max(tension) > FIVE_LB_N
    normal = rail["normal_force_n"].to_numpy(dtype=float)[contact]
    assert np.percentile(normal, 90) == pytest.approx(1.2 * 9.80665 + 20.0, rel=0.01)
    assert "no slip inside the stances" in _checks(report)["no_slip"]["detail"]
    events = log.table(schemas.RUN_EVENT)
    rail_events = events[events["source"].astype(object) == "sim.ground"]
    assert any("foot on the carriage" in m for m in rail_events["message"])


def test_the_junit_file_has_one_test_case_per_check_and_nothing_invented(drag):
    log_path, report = drag
    junit = ET.parse(log_path.parent / "report.junit.xml").getroot()
    names = [case.get("name", "") for case in junit.iter("testcase")]
    assert len(names) == len(_checks(report))
    assert not any("max(2 N" in n for n in names)  # no pull-test rule nobody asked for
    assert any(n.startswith("rescue: median stance drag force >= 22.24 N") for n in names)
    markdown = (log_path.parent / "report.md").read_text()
    assert "Checks:" in markdown and "drag\\_force" in markdown


@pytest.mark.parametrize(
    ("fault", "failing"),
    [("weak_motor=0.4", {"tracking_max"}), ("foot_friction=0.1", {"no_slip"})],
)
def test_faults_fail_the_checks_they_should(tmp_path, fault, failing):
    _, report = _run(tmp_path, _drag_text(1), [fault])
    assert report["outcome"] == "fail"
    checks = _checks(report)
    failed = {name for name, c in checks.items() if c["verdict"] == "FAIL"}
    assert failing <= failed, json.dumps(checks, indent=1)
    drag_force = checks["drag_force"]
    if fault.startswith("weak"):
        # The leg at 40 % stalls at its torque ceiling on the carriage: the load never slides.
        # (A host stall long enough can still trip the current limit: the walk is then
        # ABORTED, its tracking failure standing.)
        assert drag_force["verdict"] in ("FAIL", "ABORTED")
        assert drag_force["measured"] is None or drag_force["measured"] < FIVE_LB_N
        assert checks["tracking_max"]["measured"] > 0.01
    else:
        assert (
            "slip(s) of the foot on the carriage inside the stances" in checks["no_slip"]["detail"]
        )
        # mu 0.1 x 31.8 N at most; a slipping foot can also be ABORTED by a long host stall
        # (seen under four busy processes on two cores), its slip standing.
        assert drag_force["verdict"] in ("FAIL", "ABORTED")
        assert drag_force["measured"] is None or drag_force["measured"] < 0.2 * FIVE_LB_N


def test_an_air_walk_tracks_its_path_flat_at_speed_with_the_motors_driving(tmp_path):
    _, report = _run(tmp_path, (FIXTURES / "quick_walk.yaml").read_text())
    assert report["outcome"] == "pass", json.dumps(_checks(report), indent=1)
    checks = _checks(report)
    assert {c["verdict"] for c in checks.values()} <= {"PASS", "MARGINAL"}
    assert "no_slip" not in checks and "drag_force" not in checks
    assert checks["tracking_rms"]["measured"] < 0.002
    assert checks["work_alignment.A"]["measured"] > 0.8


def test_a_protocol_that_asks_nothing_is_not_judged_and_exits_0(run_cli, tmp_path):
    result = run_cli("run", str(FIXTURES / "pose_only.yaml"), "--out", str(tmp_path))
    assert result.exit_code == 0, result.stderr
    assert "NOT JUDGED" in result.stdout
    (run_dir,) = tmp_path.iterdir()
    report = json.loads((run_dir / "report.json").read_text())
    assert report["outcome"] == "not_judged"
    assert report["exit_code"] == 0
    assert report["runs"][0]["configurations"][0]["checks"] == []
    junit = ET.parse(run_dir / "report.junit.xml").getroot()
    assert junit.get("tests") == "0" and not list(junit.iter("testcase"))
    assert (run_dir / "report.md").read_text().startswith("# benchrig report: NOT JUDGED")
    html = (run_dir / "report.html").read_text()
    assert 'class="badge not_judged">NOT JUDGED<' in html
    again = report_for_run(run_dir / "run.mcap", tmp_path / "again")
    assert again.outcome is Outcome.NOT_JUDGED and again.exit_code == 0
    assert not any(c.verdict is Verdict.FAIL for r in again.report.runs for c in r.configurations)

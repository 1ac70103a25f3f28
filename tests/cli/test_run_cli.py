"""`benchrig run` end to end: the simulated rig by default, the report at the end, exit codes,
and bad input that never reaches the bus."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchrig.sim import SimulatedBench

ROOT = Path(__file__).resolve().parents[2]
QUICK = ROOT / "fixtures" / "protocols" / "quick_pull.yaml"
BAD = ROOT / "tests" / "protocol" / "bad"


@pytest.fixture(scope="module")
def weak_run(tmp_path_factory: pytest.TempPathFactory):
    """`benchrig run quick_pull.yaml --sim-fault weak_motor=0.7` in a subprocess-free way, one
    repeat per configuration (both configurations are what the report must name)."""
    from benchrig.cli import main

    out = tmp_path_factory.mktemp("weak")
    text = QUICK.read_text(encoding="utf-8")
    assert "      times: 2\n" in text
    protocol = tmp_path_factory.mktemp("weak-protocol") / "quick_pull.yaml"
    protocol.write_text(text.replace("      times: 2\n", "      times: 1\n"), encoding="utf-8")
    try:
        main(["run", str(protocol), "--out", str(out), "--sim-fault", "weak_motor=0.7"])
        code = 0
    except SystemExit as done:
        code = int(done.code or 0)
    (run_dir,) = out.iterdir()
    return code, run_dir


def test_the_first_line_says_the_rig_is_simulated(run_cli, tmp_path):
    result = run_cli("run", str(QUICK), "--out", str(tmp_path), "--dry-run")
    assert result.exit_code == 0, result.stderr
    assert result.stdout.splitlines()[0].startswith("benchrig run: SIMULATED rig 'simulated-bench'")
    assert not list(tmp_path.iterdir())  # a dry run records nothing


def test_a_weak_motor_fails_the_report_naming_the_configurations(weak_run):
    code, run_dir = weak_run
    assert code == 1
    report = json.loads((run_dir / "report.json").read_text())
    assert report["outcome"] == "fail"
    verdicts = {c["name"]: c["verdict"] for c in report["runs"][0]["configurations"]}
    assert verdicts == {"baseline": "FAIL", "elongated-N": "FAIL"}
    junit = (run_dir / "report.junit.xml").read_text()
    assert junit.count("<failure") == 2


def test_the_report_rebuilt_from_the_log_is_identical(weak_run, run_cli, tmp_path):
    _, run_dir = weak_run
    result = run_cli("report", str(run_dir / "run.mcap"), "--out", str(tmp_path))
    assert result.exit_code == 1
    for name in ("report.html", "report.md", "report.json", "report.junit.xml"):
        assert (tmp_path / name).read_bytes() == (run_dir / name).read_bytes(), name


def _hardware_style_rig(bench: SimulatedBench, path: Path) -> Path:
    """A rig file that is not simulated but whose endpoints are a running twin."""
    path.write_text(f"""\
rig: twin-as-hardware
can: {{interface: virtual, channel: {bench.can_channel}}}
motors:
  A: {{id: 1, calibration: {{offset: -2.622014188663085 rad}}}}
  D: {{id: 2}}
scale: {{kind: serial, port: {bench.scale_port}}}
geometry: {{A: 10 cm, B: 20 cm, C: 20 cm, D: 10 cm, E: 5 cm, N: 10 cm}}
""")
    return path


@pytest.mark.parametrize(
    "name",
    ["unknown_step.yaml", "current_above_limit.yaml", "unreachable_pose.yaml", "yaml_syntax.yaml"],
)
def test_bad_protocols_exit_2_and_the_twin_bus_sees_no_frame(run_cli, tmp_path, name):
    with SimulatedBench(protocol="mit-v3") as bench:
        rig = _hardware_style_rig(bench, tmp_path / "rig.yaml")
        result = run_cli(
            "run", str(BAD / name), "--rig", str(rig), "--out", str(tmp_path / "o"), "--yes"
        )
        counters = bench.counters()
    assert result.exit_code == 2, result.stderr
    assert f"{BAD / name}:" in result.stderr
    assert counters["node"]["frames_seen"] == 0
    assert all(counters[m]["received"] == 0 for m in ("A", "D"))
    assert not (tmp_path / "o").exists()  # nothing recorded either: nothing happened


def test_a_bad_sim_fault_is_refused_before_anything_starts(run_cli, tmp_path):
    result = run_cli("run", str(QUICK), "--out", str(tmp_path), "--sim-fault", "weak_moter=0.7")
    assert result.exit_code == 2
    assert "did you mean 'weak_motor'" in result.stderr
    assert not list(tmp_path.iterdir())

"""`benchrig calibrate` on logs of the as-built twin (calib_twin.FAULTS): the JSON contract, the
twin's true values recovered, the holdout, the calibrated rig file, the pull run judged with it,
and the refusals (exit 2) of what the logs cannot tell."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import pytest
from calib_twin import TRUE, TwinLogs
from ruamel.yaml import YAML

from benchrig.protocol import load_rig


def _calibrate(run_cli: Any, *args: str) -> dict[str, Any]:
    done = run_cli("calibrate", *args, "--json")
    assert done.exit_code == 0, done.stderr
    result: dict[str, Any] = json.loads(done.stdout)
    return result


@pytest.fixture(scope="module")
def everything(twin_logs: TwinLogs, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """torque constant, friction and both offsets fitted, the rig written, the pull judged."""
    import contextlib

    from benchrig.cli import main

    out = tmp_path_factory.mktemp("calibrated") / "calibrated.yaml"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.suppress(SystemExit):
        main(
            [
                "calibrate",
                str(twin_logs.calibration),
                "--fit",
                "torque_constant",
                "--fit",
                "friction",
                "--fit",
                "offset",
                "--write-rig",
                str(out),
                "--judge",
                str(twin_logs.pull),
                "--json",
            ]
        )
    result: dict[str, Any] = json.loads(stdout.getvalue())
    result["_out"] = out
    return result


def test_json_contract(everything: dict[str, Any], twin_logs: TwinLogs) -> None:
    assert everything["schema_version"] == 1
    assert everything["samples"] == 2 * 2 * 3 * 3  # configurations x poses x levels x samples
    assert [log["path"] for log in everything["logs"]] == [str(twin_logs.calibration)]
    assert len(everything["logs"][0]["sha256"]) == 64
    assert set(everything["parameters"]) == set(TRUE)
    for entry in everything["parameters"].values():
        lo, hi = entry["ci95"]
        assert lo < entry["value"] < hi
        assert entry["unit"] in ("N·m/A", "N·m", "rad")
    assert everything["identifiable"] is True
    assert everything["holdout"] == []
    names = set(TRUE)
    assert set(everything["correlation"]) == names
    for a in names:
        assert everything["correlation"][a][a] == pytest.approx(1.0)
        for b in names:
            assert everything["correlation"][a][b] == pytest.approx(everything["correlation"][b][a])


def test_the_twins_true_values_are_recovered(everything: dict[str, Any]) -> None:
    """Every true value inside its interval. One run, so a 95 % interval misses now and then:
    the assertion allows 1.5 half-widths (about 3 standard uncertainties); the 95 % coverage
    itself is measured over many seeds in test_fit_synthetic.py."""
    for name, truth in TRUE.items():
        entry = everything["parameters"][name]
        lo, hi = entry["ci95"]
        half = (hi - lo) / 2
        assert abs(entry["value"] - truth) <= 1.5 * half, f"{name}: {entry} truth {truth}"
    kt = everything["parameters"]["torque_constant_nm_per_a"]
    assert kt["ci95"][1] < kt["rig"]  # the rig file's 0.78 N·m/A is excluded
    assert 0.1 < everything["residual_rms_n"] < 1.0


def test_the_written_rig_changes_only_the_fitted_values(
    everything: dict[str, Any], twin_logs: TwinLogs
) -> None:
    out: Path = everything["_out"]
    original, written = twin_logs.rig.read_text(), out.read_text()
    for line in original.splitlines():
        if line.lstrip().startswith("#"):
            assert line in written  # comments kept
    lines = written.splitlines()
    assert lines[0] == original.splitlines()[0]  # the schema comment stays first
    assert lines[1].startswith("# calibrated: benchrig calibrate ")
    assert everything["logs"][0]["sha256"] in lines[2]
    rig = load_rig(out).model
    params = everything["parameters"]
    for m in ("A", "D"):
        motor = rig.motors[m]
        assert motor.torque_constant == pytest.approx(
            params["torque_constant_nm_per_a"]["value"], rel=1e-4
        )
        assert motor.calibration.offset == pytest.approx(
            params[f"offset_rad.{m}"]["value"], abs=1e-5
        )
    friction = rig.uncertainty.friction
    assert isinstance(friction, dict)
    assert friction["A"].value == pytest.approx(params["friction_nm"]["value"], rel=1e-3)
    assert friction["A"].u == pytest.approx(params["friction_nm"]["u"], rel=1e-2)
    yaml = YAML(typ="safe")
    before, after = yaml.load(original), yaml.load(written)
    for m in ("A", "D"):
        for key in ("torque_constant", "calibration"):
            before["motors"][m].pop(key)
            after["motors"][m].pop(key)
    for key in ("torque_constant", "friction", "calibration_offset"):
        before["uncertainty"].pop(key)
        after["uncertainty"].pop(key)
    assert before == after  # nothing else changed


def test_the_pull_run_passes_with_the_calibrated_rig(everything: dict[str, Any]) -> None:
    (judged,) = everything["judged"]
    assert judged["verdict_rig"] == "FAIL"
    assert judged["verdict_calibrated"] == "PASS"
    assert abs(judged["en_calibrated"]) < abs(judged["en_rig"])


def test_holdout_generalises_and_beats_the_rig(run_cli: Any, twin_logs: TwinLogs) -> None:
    found = _calibrate(run_cli, str(twin_logs.calibration), "--holdout", "elongated-N")
    (held,) = found["holdout"]
    assert held["configuration"] == "elongated-N"
    assert abs(held["en"]) <= 1.0
    assert abs(held["en_rig"]) > 1.0
    expected = (held["measured_n"] - held["predicted_n"]) / math.hypot(
        held["U_measured_n"], held["U_predicted_n"]
    )
    assert held["en"] == pytest.approx(expected)


def test_the_calibrated_rig_judges_the_holdout_better(
    run_cli: Any, everything: dict[str, Any], twin_logs: TwinLogs
) -> None:
    """The holdout judged with the written rig's values (``--rig``) agrees better than with
    the rig the twin was run with."""
    log = str(twin_logs.calibration)
    own = _calibrate(run_cli, log, "--holdout", "baseline")
    calibrated = _calibrate(run_cli, log, "--holdout", "baseline", "--rig", str(everything["_out"]))
    assert abs(calibrated["holdout"][0]["en_rig"]) < abs(own["holdout"][0]["en_rig"])


def test_per_motor_constants_from_one_pose_and_level_are_refused(
    run_cli: Any, twin_logs: TwinLogs
) -> None:
    done = run_cli("calibrate", str(twin_logs.pull), "--per-motor", "--json")
    assert done.exit_code == 2
    assert done.stdout == ""
    assert "torque_constant_nm_per_a.A" in done.stderr
    assert "torque_constant_nm_per_a.D" in done.stderr


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--holdout", "nowhere"), "nowhere"),
        (("--fit", "stiffness"), "stiffness"),
        (("--loss", "square"), "square"),
    ],
)
def test_bad_input_exits_2(
    run_cli: Any, twin_logs: TwinLogs, args: tuple[str, ...], words: str
) -> None:
    done = run_cli("calibrate", str(twin_logs.calibration), *args)
    assert done.exit_code == 2
    assert words in done.stderr


def test_plots_are_written(run_cli: Any, twin_logs: TwinLogs, tmp_path: Path) -> None:
    found = _calibrate(run_cli, str(twin_logs.calibration), "--plot-dir", str(tmp_path))
    assert sorted(Path(p).name for p in found["figures"]) == [
        "measured_vs_fitted.png",
        "residuals_vs_configuration.png",
        "residuals_vs_current.png",
    ]
    for path in found["figures"]:
        assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_run_on_the_calibrated_rig_says_so_in_its_report(
    everything: dict[str, Any], twin_logs: TwinLogs, twin_runs: Any
) -> None:
    import hashlib

    from benchrig.report import build_report, to_json_dict

    out: Path = everything["_out"]
    run = twin_runs("pose_only.yaml", [], out)  # the shortest fixture run: only its rig matters
    assert run.result.outcome == "completed", run.result.reason
    (report,) = to_json_dict(build_report([run.result.log_path]))["runs"]
    found = report["rig_calibration"]
    assert found["rig_sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    assert found["fitted_from"] == [
        {"sha256": everything["logs"][0]["sha256"], "path": str(twin_logs.calibration)}
    ]
    assert "torque_constant_nm_per_a" in found["stamp"]
    (uncalibrated,) = to_json_dict(build_report([twin_logs.pull]))["runs"]
    assert uncalibrated["rig_calibration"] is None

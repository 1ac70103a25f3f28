"""`benchrig report LOG... [--out DIR]`: summary, files and exit codes."""

from __future__ import annotations

import json
import shutil


def test_passing_log_exits_0(run_cli, fixture_logs, tmp_path):
    result = run_cli("report", str(fixture_logs["pass"]), "--out", str(tmp_path))
    assert result.exit_code == 0, result.stderr
    assert "PASS" in result.stdout and "baseline" in result.stdout
    assert (tmp_path / "report.html").is_file()
    assert json.loads((tmp_path / "report.json").read_text())["outcome"] == "pass"


def test_weak_motor_exits_1_naming_the_configurations(run_cli, fixture_logs, tmp_path):
    result = run_cli("report", str(fixture_logs["weak"]), "--out", str(tmp_path))
    assert result.exit_code == 1
    assert "configurations failed: baseline, elongated-N" in " ".join(result.stdout.split())


def test_aborted_run_exits_1(run_cli, fixture_logs, tmp_path):
    result = run_cli("report", str(fixture_logs["silent"]), "--out", str(tmp_path))
    assert result.exit_code == 1
    assert "ABORTED" in result.stdout and "SKIPPED" in result.stdout
    assert "motor A stopped answering" in " ".join(result.stdout.split())


def test_default_folder_is_next_to_the_first_log(run_cli, fixture_logs, tmp_path):
    log = shutil.copyfile(fixture_logs["pass"], tmp_path / "run.mcap")
    other = shutil.copyfile(fixture_logs["weak"], tmp_path / "other.mcap")
    result = run_cli("report", str(log), str(other))
    assert result.exit_code == 1
    data = json.loads((tmp_path / "report.json").read_text())
    assert [run["outcome"] for run in data["runs"]] == ["pass", "fail"]
    assert data["trends"][0]["protocol"] == "quick_pull"


def test_unreadable_log_exits_2(run_cli, tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    result = run_cli("report", str(junk), "--out", str(tmp_path / "out"))
    assert result.exit_code == 2
    assert "error:" in result.stderr and "not a readable MCAP log" in result.stderr
    assert not (tmp_path / "out").exists()
    missing = run_cli("report", str(tmp_path / "nope.mcap"))
    assert missing.exit_code == 2 and "no such log file" in missing.stderr


def test_mcap_without_a_plan_is_not_a_run_log(run_cli, tmp_path):
    from benchrig.record import Recorder

    path = tmp_path / "bare.mcap"
    with Recorder(path) as recorder:
        recorder.start({"benchrig": {"simulated": "true"}})
    result = run_cli("report", str(path), "--out", str(tmp_path / "out"))
    assert result.exit_code == 2
    assert "not a benchrig run log: it has no plan.json attachment" in result.stderr

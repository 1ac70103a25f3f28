"""MIT range overrides in a rig file reach the drivers and the twins: a simulated rig whose
firmware packs velocity over ±50 rad/s runs and passes; one whose two motors disagree is
refused when the rig opens, before anything moves; an unknown range name is refused with its file line."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ONE_PULL = ROOT / "fixtures" / "protocols" / "one_pull.yaml"
SIM_RIG = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text()


def _rig(tmp_path: Path, a: str, d: str) -> Path:
    text = SIM_RIG.replace("    id: 104\n", f"    id: 104\n    ranges: {a}\n", 1)
    text = text.replace("    id: 105\n", f"    id: 105\n    ranges: {d}\n", 1)
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    return path


def test_a_rig_with_other_ranges_runs_on_twins_that_share_them(cli_twin_run):
    # The shared run: V ±50 rad/s and T ±15 N·m on both motors (conftest.cli_twin_run).
    assert cli_twin_run.exit_code == 0, cli_twin_run.stderr
    assert cli_twin_run.summary["outcome"] == "completed", cli_twin_run.summary["reason"]
    assert cli_twin_run.summary["report"]["outcome"] == "pass"
    from benchrig.record import open_log

    rig = open_log(cli_twin_run.log_path).attachments["rig.yaml"].data.decode()
    assert rig.count("ranges: {v_max: 50 rad/s, t_max: 15 N·m}") == 2


def test_motors_with_different_ranges_are_refused_on_the_simulated_rig(run_cli, tmp_path):
    rig = _rig(tmp_path, "{v_max: 50 rad/s}", "{}")
    result = run_cli("run", str(ONE_PULL), "--rig", str(rig), "--out", str(tmp_path / "runs"))
    assert result.exit_code == 2  # refused when the twins are built: nothing moved
    assert "the simulated rig runs both motors on the same MIT ranges" in result.stdout


def test_an_unknown_range_is_named_with_its_line(run_cli, tmp_path):
    rig = _rig(tmp_path, "{v_maks: 50 rad/s}", "{}")
    result = run_cli("validate", str(ONE_PULL), "--rig", str(rig))
    assert result.exit_code == 2
    assert "motors.A.ranges.v_maks: unknown key 'v_maks' (did you mean 'v_max'?)" in result.stderr
    assert f"{rig}:" in result.stderr

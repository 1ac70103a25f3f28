"""`benchrig sim ...` end to end in process: JSON shapes, values, and bad arguments."""

import json

import pytest

from benchrig.model import PAPER_WORKSPACE_AREAS_M2


def test_workspace_json_lists_every_preset_with_the_paper_area(run_cli):
    result = run_cli("sim", "workspace", "--json", "--resolution-mm", "2")
    assert result.exit_code == 0, result.stderr
    payload = json.loads(result.stdout)
    assert payload["resolution_m"] == pytest.approx(0.002)
    names = [c["name"] for c in payload["configurations"]]
    assert names == list(PAPER_WORKSPACE_AREAS_M2)
    for config in payload["configurations"]:
        assert set(config["lengths_m"]) == {"A", "B", "C", "D", "E", "N"}
        assert config["paper_area_m2"] == PAPER_WORKSPACE_AREAS_M2[config["name"]]
        assert config["area_m2"] == pytest.approx(config["paper_area_m2"], abs=0.002)


def test_workspace_plot_dir_writes_one_png_per_preset(run_cli, tmp_path):
    result = run_cli(
        "sim",
        "workspace",
        "-c",
        "baseline",
        "-c",
        "elongated-N",
        "--resolution-mm",
        "4",
        "--plot-dir",
        str(tmp_path),
    )
    assert result.exit_code == 0, result.stderr
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["workspace-baseline.png", "workspace-elongated-N.png"]
    assert all((tmp_path / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


def test_point_json_reports_kinematics_and_statics(run_cli):
    result = run_cli("sim", "point", "--config", "baseline", "--x", "0.05", "--y", "-0.2", "--json")
    assert result.exit_code == 0, result.stderr
    point = json.loads(result.stdout)
    assert point["reachable"] and point["usable"]
    assert set(point["q_rad"]) == {"A", "B", "C", "D"}
    assert point["elbows_m"]["C"][0] == pytest.approx(0.2, abs=1e-9)  # q_D = 0 here
    assert len(point["jacobian"]) == 2 and len(point["jacobian"][0]) == 2
    assert point["condition_number"] >= 1.0
    assert point["max_force_per_nm"]["x"] == pytest.approx(14.04, abs=0.01)
    assert point["torque_signs"]["x"] == [1, 1]


def test_point_with_length_overrides_changes_the_answer(run_cli):
    base = json.loads(run_cli("sim", "point", "--x", "0.05", "--y", "-0.2", "--json").stdout)
    longer = run_cli("sim", "point", "--lengths", "N=12 cm", "--x", "0.05", "--y", "-0.2", "--json")
    assert longer.exit_code == 0, longer.stderr
    assert json.loads(longer.stdout)["q_rad"]["D"] != pytest.approx(base["q_rad"]["D"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["sim", "point", "--config", "nope", "--x", "0", "--y", "-0.2"], "unknown configuration"),
        (["sim", "point", "--lengths", "A=-1", "--x", "0", "--y", "-0.2"], "must be > 0"),
        (["sim", "point", "--x", "0.05", "--y", "-0.6"], "unreachable"),
        (["sim", "point", "--lengths", "A=3 parsecs", "--x", "0", "--y", "-0.2"], "unknown unit"),
        (["sim", "stance", "--stride-mm", "900"], "wider than the whole workspace"),
        (["sim", "stance", "--stride-mm", "560"], "no flat stance of 560 mm"),
        (["sim", "workspace", "--config", "baseline", "--resolution-mm", "0"], ""),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(run_cli, args, message):
    result = run_cli(*args)
    assert result.exit_code == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_stance_json_gives_a_start_pose_inside_the_ceiling(run_cli):
    result = run_cli(
        "sim", "stance", "-c", "elongated-N", "--stride-mm", "80", "--json", "--resolution-mm", "2"
    )
    assert result.exit_code == 0, result.stderr
    stance = json.loads(result.stdout)
    assert stance["x_start_m"] - stance["x_end_m"] == pytest.approx(0.08)
    assert stance["max_condition_number"] <= 10.0
    assert stance["start_pose"]["foot_m"] == [stance["x_start_m"], stance["y_m"]]


def test_version_and_help(run_cli):
    from benchrig import __version__

    assert run_cli("--version").stdout.strip() == f"benchrig {__version__}"
    assert "sim" in run_cli("--help").stdout


def test_forces_writes_a_png_of_three_maps(run_cli, tmp_path):
    plot = tmp_path / "maps.png"
    result = run_cli(
        "sim", "forces", "-c", "retracted-BC", "--plot", str(plot), "--resolution-mm", "4"
    )
    assert result.exit_code == 0, result.stderr
    data = plot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width = int.from_bytes(data[16:20], "big")
    height = int.from_bytes(data[20:24], "big")
    assert width > 2.5 * height  # three panels side by side

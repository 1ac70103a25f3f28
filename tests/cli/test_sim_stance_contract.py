"""`benchrig sim stance --clearance-mm --direction --json`: the contract of issue 12."""

import json

import pytest


def _stance(run_cli, *args):
    result = run_cli("sim", "stance", "--json", "--kappa-max", "6", "--resolution-mm", "2", *args)
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)


def test_direction_names_the_end_where_the_stance_starts_and_both_ends_are_reported(run_cli):
    common = ("-c", "retracted-BC", "--clearance-mm", "30")
    minus = _stance(run_cli, *common, "--direction", "-x")
    plus = _stance(run_cli, *common, "--direction", "+x")
    # -x: the stance starts at its -x end (the smaller x) and the foot sweeps towards +x.
    assert minus["x_start_m"] < minus["x_end_m"] and plus["x_start_m"] > plus["x_end_m"]
    assert minus["direction"] == "-x" and plus["direction"] == "+x"
    # The same stance, walked either way: the ends swap, with their forces.
    assert minus["y_m"] == pytest.approx(plus["y_m"])
    assert minus["x_start_m"] == pytest.approx(plus["x_end_m"])
    assert minus["start_max_fx_per_nm"] == pytest.approx(plus["other_end_max_fx_per_nm"])
    assert minus["other_end_max_fx_per_nm"] == pytest.approx(plus["start_max_fx_per_nm"])
    assert minus["start_max_fx_per_nm"] == pytest.approx(minus["start_pose"]["max_fx_per_nm"])
    assert 0 < minus["start_sensitivity_per_mm"] < 1
    assert minus["refined"] and minus["clearance_m"] == pytest.approx(0.03)


def test_start_force_and_sensitivity_agree_with_sim_point(run_cli):
    stance = _stance(run_cli, "-c", "elongated-N")
    x, y = stance["x_start_m"], stance["y_m"]

    def fx_at(dx, dy):
        out = run_cli(
            "sim", "point", "-c", "elongated-N", "--x", str(x + dx), "--y", str(y + dy), "--json"
        )
        return json.loads(out.stdout)["max_force_per_nm"]["x"]

    assert fx_at(0, 0) == pytest.approx(stance["start_max_fx_per_nm"], rel=1e-9)
    h = 1e-4
    gx = (fx_at(h, 0) - fx_at(-h, 0)) / (2 * h)
    gy = (fx_at(0, h) - fx_at(0, -h)) / (2 * h)
    relative_per_mm = (gx**2 + gy**2) ** 0.5 / fx_at(0, 0) * 1e-3
    assert stance["start_sensitivity_per_mm"] == pytest.approx(relative_per_mm, rel=0.02)


def test_the_default_direction_starts_at_the_plus_x_end(run_cli):
    default = _stance(run_cli, "-c", "baseline")
    assert default["direction"] == "+x" and default["x_start_m"] > default["x_end_m"]


def test_a_bad_direction_is_refused(run_cli):
    result = run_cli("sim", "stance", "--direction", "left")
    assert result.exit_code == 2
    assert "--direction must be -x or +x" in result.stderr + result.stdout

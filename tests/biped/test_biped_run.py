"""The biped on its twin: four AK60-6 twins on one virtual bus, one gait cycle of both legs
(alternating), a morph to rescue mode; and a silent motor on one leg stopping all four."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.record import BenchLog, open_log
from benchrig.report.analysis import analyse_run
from benchrig.report.source import read_run
from benchrig.runner import RunOptions, RunResult, run_plan

ROOT = Path(__file__).resolve().parents[2]
BIPED_RIG = ROOT / "protocols" / "rigs" / "sim-biped.yaml"
MOTORS = ("left.A", "left.D", "right.A", "right.D")
QUICK = ROOT / "fixtures" / "protocols" / "biped_quick.yaml"


@dataclass
class BipedRun:
    """A finished run on the simulated biped and its twins."""

    result: RunResult
    log: BenchLog
    sim: Any


def _run_biped(out_dir: Path, faults: list[str] | None = None) -> BipedRun:
    protocol, rig = load_protocol(QUICK), load_rig(BIPED_RIG)
    seen: dict[str, Any] = {}
    options = RunOptions(
        out_dir=out_dir,
        sim_faults=faults or [],
        on_session=lambda session: seen.setdefault("sim", session.sim),
    )
    result = run_plan(make_plan(protocol, rig), protocol, rig, lambda t, a: "yes", options)
    return BipedRun(result, open_log(result.log_path), seen.get("sim"))


@pytest.fixture(scope="module")
def biped_run(tmp_path_factory: pytest.TempPathFactory) -> BipedRun:
    return _run_biped(tmp_path_factory.mktemp("biped"))


def test_the_biped_runs_four_motors_and_morphs_after_its_gait(biped_run: BipedRun) -> None:
    assert biped_run.result.outcome == "completed", biped_run.result.reason
    log = biped_run.log
    for motor in MOTORS:
        states = log.table(f"/motor/{motor}/state")
        assert states is not None and len(states) > 500, motor
        walks = log.table(f"/motor/{motor}/command")
        assert (walks["kind"] == "walk").sum() > 200, motor
    steps = log.table("/protocol/step")
    gait_end = steps[(steps["kind"] == "follow_path") & (steps["event"] == "end")]
    geometry = log.table("/protocol/geometry")
    rescue = geometry[geometry["configuration"] == "rescue"]
    assert len(rescue) == 1
    assert rescue["log_time_ns"].iloc[0] > gait_end["log_time_ns"].iloc[0]
    row = rescue.iloc[0]
    assert row["lengths_m.B"] == pytest.approx(0.18) and row["lengths_m.C"] == pytest.approx(0.18)
    assert row["lengths_m.N"] == pytest.approx(0.13)
    # The capstans and stages of both legs reached the rescue lengths.
    for axis, target in (("left.N", 130.0), ("right.B", 180.0), ("right.C", 180.0)):
        stage = log.table(f"/stage/{axis}/position")
        assert stage["position_mm"].iloc[-1] == pytest.approx(target, abs=0.5), axis


def test_the_morph_keeps_every_motor_commanded(biped_run: BipedRun) -> None:
    log = biped_run.log
    steps = log.table("/protocol/step")
    morph = steps[steps["label"].str.startswith("morph")]
    start, end = (int(t) for t in morph["log_time_ns"])
    for motor in MOTORS:
        commands = log.table(f"/motor/{motor}/command")
        inside = commands[(commands["log_time_ns"] > start) & (commands["log_time_ns"] < end)]
        assert len(inside) > 100
        assert set(inside["kind"]) <= {
            "walk",
            "track",
            "hold",
        }  # the gait's last hold, then the morph's
        assert (inside["kp"] > 0).all()  # held, never limp


def test_the_legs_walk_half_a_cycle_apart(biped_run: BipedRun) -> None:
    log = biped_run.log
    first = {}
    for motor in ("left.A", "right.A"):
        commands = log.table(f"/motor/{motor}/command")
        walk = commands[commands["kind"] == "walk"]
        first[motor] = float(walk["position_rad"].iloc[0])
    # Left starts at the stance's start, right half a cycle (0.5 s of 1 s) later on the path.
    assert abs(first["left.A"] - first["right.A"]) > 0.05


def test_the_report_judges_each_leg(biped_run: BipedRun) -> None:
    report = analyse_run(read_run(biped_run.result.log_path))
    legs = [(c.name, c.leg) for c in report.configurations]
    assert ("search", "left") in legs and ("search", "right") in legs
    search = [c for c in report.configurations if c.name == "search"]
    for config in search:
        names = {check.name for check in config.checks}
        assert {"tracking_rms", "tracking_max"} <= names, config.leg


def test_the_bus_log_holds_the_four_motors_frames(biped_run: BipedRun) -> None:
    tx = biped_run.log.table("/can/tx")
    ids = set(tx["arbitration_id"].astype(int))
    assert {0x800 | m for m in (104, 105, 106, 107)} <= ids


def test_a_silent_motor_on_one_leg_stops_all_four_safely(tmp_path: Path) -> None:
    run = _run_biped(tmp_path, ["motor_silent=right.D@1.5"])
    assert run.result.outcome == "aborted"
    assert run.result.exit_code == 3
    assert "right.D" in run.result.reason and "stopped answering" in run.result.reason
    safe = run.log.metadata["benchrig.safe_state"]
    assert safe["verified"] == "true"
    assert set(MOTORS) <= set(safe)
    for name, twin in run.sim.twins.items():
        last = twin.last_frame()
        assert last is not None, name
        assert last.data_hex == "0000007fff7ff7ff", name  # the zero-torque MIT frame


def test_the_views_draw_both_legs_side_by_side_and_the_morph(
    biped_run: BipedRun, tmp_path: Path
) -> None:
    from benchrig.viz import read_rrd, rebuild_from_log

    path = tmp_path / "biped.rrd"
    rebuild_from_log(biped_run.log, save=path)
    contents = read_rrd(path)
    for leg in ("left", "right"):
        assert f"/leg/{leg}/links" in contents.temporal, leg
        assert f"/leg/{leg}/foot/measured" in contents.temporal, leg
    assert "/leg/links" not in contents.temporal  # no one-leg drawing of a biped
    # The morph: both legs' capstans and stages move, and the geometry changes in the lane.
    for axis, target in (("left.N", 130.0), ("right.B", 180.0)):
        (rows,) = contents.temporal[f"/stage/{axis}/position"].values()
        assert len(rows) > 2, axis
        assert rows[-1][1][0] == pytest.approx(target, abs=0.5), axis
    lane = contents.temporal["/protocol/configuration"]
    assert any("rescue" in str(rows) for rows in lane.values())

"""The translator on hand-made batches: what it draws, what it refuses, what it carries."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rerun as rr

from benchrig.model import forward_kinematics, preset
from benchrig.viz import RunContext, Translator, ViewOptions, paths, read_rrd
from benchrig.viz.columns import RowColumns

T0 = 1_797_000_000_000_000_000
MS = 1_000_000
BASELINE = preset("baseline").as_dict()


def translate(tmp_path, batches, options=None):
    rec = rr.RecordingStream("benchrig_test", make_default=False)
    rec.save(tmp_path / "t.rrd")
    translator = Translator(RunContext(), options)
    translator.log_static(rec)
    for batch in batches:
        translator.feed(rec, batch)
    rec.flush()
    rec.disconnect()
    return read_rrd(tmp_path / "t.rrd")


def states(motor, times, angles):
    return {
        f"/motor/{motor}/state": RowColumns(
            list(times), [{"joint_angle_rad": a, "current_a": 0.0} for a in angles]
        )
    }


def geometry(t, name, lengths):
    return {
        "/protocol/geometry": RowColumns(
            [t], [{"configuration": name, **{f"lengths_m.{k}": v for k, v in lengths.items()}}]
        )
    }


def test_the_leg_pairs_each_motor_with_the_others_latest_angle(tmp_path):
    q_a, q_d = -3.2, 1.0
    batch = {
        **geometry(T0, "baseline", BASELINE),
        **states("A", [T0 + 1 * MS, T0 + 30 * MS], [q_a, q_a + 0.01]),
        **states("D", [T0 + 15 * MS], [q_d]),
    }
    contents = translate(tmp_path, [batch], ViewOptions(leg_rate_hz=None))
    feet = contents.rows(paths.FOOT_MEASURED, "Points2D:positions")
    # At 1 ms only A is known: no leg. At 15 ms: A's first angle with D. At 30 ms: A's second.
    assert [t for t, _ in feet] == [T0 + 15 * MS, T0 + 30 * MS]
    lengths = preset("baseline")
    np.testing.assert_allclose(feet[0][1][0], forward_kinematics(lengths, q_a, q_d).foot, atol=1e-6)
    np.testing.assert_allclose(
        feet[1][1][0], forward_kinematics(lengths, q_a + 0.01, q_d).foot, atol=1e-6
    )


def test_state_carries_across_batches(tmp_path):
    first = {**geometry(T0, "baseline", BASELINE), **states("D", [T0 + 5 * MS], [1.0])}
    second = states("A", [T0 + 50 * MS], [-3.2])
    contents = translate(tmp_path, [first, second])
    feet = contents.rows(paths.FOOT_MEASURED, "Points2D:positions")
    assert [t for t, _ in feet] == [T0 + 50 * MS]


def test_no_leg_before_a_geometry_and_none_after_a_bad_one(tmp_path):
    bad = dict(BASELINE, A=0.0)
    batch = {
        **states("A", [T0 + i * 20 * MS for i in range(6)], [-3.2] * 6),
        **states("D", [T0 + i * 20 * MS for i in range(6)], [1.0] * 6),
    }
    geometries = {
        "/protocol/geometry": RowColumns(
            [T0 + 30 * MS, T0 + 70 * MS],
            [
                {"configuration": "baseline", **{f"lengths_m.{k}": v for k, v in BASELINE.items()}},
                {"configuration": "broken", **{f"lengths_m.{k}": v for k, v in bad.items()}},
            ],
        )
    }
    contents = translate(tmp_path, [{**batch, **geometries}])
    feet = contents.rows(paths.FOOT_MEASURED, "Points2D:positions")
    assert [t for t, _ in feet] == [T0 + 40 * MS, T0 + 60 * MS]
    events = [v[0] for _, v in contents.rows(paths.LOG_EVENTS, "TextLog:text")]
    assert len(events) == 1 and events[0].startswith("geometry broken not drawn: link length A")


def test_motor_errors_are_logged_when_they_change(tmp_path):
    rows = [
        {"joint_angle_rad": 0.0, "error": code, "error_name": name}
        for code, name in (
            (0, "none"),
            (3, "over_temperature"),
            (3, "over_temperature"),
            (0, "none"),
        )
    ]
    times = [T0 + i * MS for i in range(4)]
    contents = translate(tmp_path, [{"/motor/A/state": RowColumns(times, rows)}])
    events = contents.rows(paths.LOG_EVENTS, "TextLog:text")
    assert [(t, v[0]) for t, v in events] == [
        (times[1], "motor A: error over_temperature (code 3)"),
        (times[3], "motor A: error cleared"),
    ]
    levels = [v[0] for _, v in contents.rows(paths.LOG_EVENTS, "TextLog:level")]
    assert levels == ["WARN", "INFO"]


def test_null_temperatures_are_gaps_not_zeros(tmp_path):
    rows = [{"joint_angle_rad": 0.0, "temperature_c": v} for v in (30.0, None, 31.0)]
    times = [T0 + i * MS for i in range(3)]
    contents = translate(tmp_path, [{"/motor/D/state": RowColumns(times, rows)}])
    assert contents.rows(paths.motor("D", "temperature"), "Scalars:scalars") == [
        (times[0], [30.0]),
        (times[1], []),
        (times[2], [31.0]),
    ]


def test_options_are_checked():
    with pytest.raises(ValueError, match="leg_rate_hz must be > 0 Hz"):
        ViewOptions(leg_rate_hz=0.0)
    with pytest.raises(ValueError, match="workspace_resolution_m must be > 0 m"):
        ViewOptions(workspace_resolution_m=-1.0)
    assert math.isclose(ViewOptions().arrow_m_per_n, 0.001)

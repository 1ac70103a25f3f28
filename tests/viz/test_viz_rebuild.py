"""Views rebuilt from the passing fixture log, read back from the .rrd and checked against
values computed here from the log's own tables."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rerun.chunk import RrdReader
from vizkit import PASS_LOG, TRUNCATED_LOG, foot_at, geometry_at

from benchrig.model import workspace
from benchrig.plots import LINK_COLOURS
from benchrig.viz import paths, rebuild_from_log
from benchrig.viz.style import ARROW_M_PER_N, LINK_ORDER, rgb

EXPECTED_ENTITIES = {
    "/leg",
    "/leg/links",
    "/leg/joints",
    "/leg/foot/measured",
    "/leg/foot/target",
    "/leg/force/predicted",
    "/leg/force/measured",
    "/leg/workspace/outline",
    "/leg/workspace/max_fx",
    "/scale/force/measured",
    "/scale/force/predicted",
    "/protocol/step",
    "/protocol/configuration",
    "/protocol/repeat",
    "/protocol/prompt",
    "/log/protocol",
    "/log/events",
    "/log/run",
    *(
        f"/motor/{m}/{q}"
        for m in "AD"
        for q in (
            "current/commanded",
            "current/reported",
            "torque/commanded",
            "torque/reported",
            "joint_angle/commanded",
            "joint_angle/reported",
            "temperature",
            "mode",
        )
    ),
}


def rgba(hex_colour: str) -> int:
    r, g, b = rgb(hex_colour)
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


def test_rebuild_writes_every_view_entity_and_the_blueprint(rebuilt):
    assert EXPECTED_ENTITIES <= rebuilt.rrd.entities
    assert rebuilt.rrd.blueprints == 1
    assert rebuilt.result.windows == 1
    assert rebuilt.result.rows_sent > 50_000


def test_every_temporal_row_is_on_the_log_timeline_only(rebuilt):
    # No SDK-injected wall-clock timelines: the rebuilt views live on the log's own clock.
    for chunk in RrdReader(rebuilt.path).stream().to_chunks():
        if chunk.is_static or chunk.entity_path.startswith("/__"):
            continue
        assert chunk.timeline_names == [paths.TIMELINE], chunk.entity_path


def test_scale_force_rows_are_the_samples_of_the_log(rebuilt):
    table = rebuilt.log.table("/scale/sample")
    rows = rebuilt.rrd.rows(paths.SCALE_MEASURED, "Scalars:scalars")
    assert [t for t, _ in rows] == table["log_time_ns"].tolist()
    assert [v[0] for _, v in rows] == table["force_n"].tolist()
    sample = table.iloc[5]
    assert dict(rows)[int(sample["log_time_ns"])] == [sample["force_n"]]


def test_predicted_scale_force_rows_are_the_predictions(rebuilt):
    table = rebuilt.log.table("/model/prediction")
    rows = rebuilt.rrd.rows(paths.SCALE_PREDICTED, "Scalars:scalars")
    assert [t for t, _ in rows] == table["log_time_ns"].tolist()
    assert [v[0] for _, v in rows] == table["scale_force_n"].tolist()


def test_measured_foot_is_forward_kinematics_of_the_logged_joint_angles(rebuilt):
    rows = rebuilt.rrd.rows(paths.FOOT_MEASURED, "Points2D:positions")
    assert len(rows) > 1000
    for t, value in (rows[0], rows[len(rows) // 3], rows[-1]):
        np.testing.assert_allclose(value[0], foot_at(rebuilt.log, t), atol=1e-6)
    # Rows on both configurations: the second geometry's ground link is twice as long.
    links = dict(rebuilt.rrd.rows(paths.LEG_LINKS, "LineStrips2D:strips"))
    first, last = links[rows[0][0]], links[rows[-1][0]]
    assert first[0][1][0] == pytest.approx(0.1)  # N strip ends at D_o = (L_N, 0)
    assert last[0][1][0] == pytest.approx(0.2)


def test_leg_is_drawn_at_most_once_per_10_ms_and_at_every_10_ms_with_replies(rebuilt):
    log = rebuilt.log
    rows = rebuilt.rrd.rows(paths.FOOT_MEASURED, "Points2D:positions")
    times = np.array([t for t, _ in rows])
    replies = np.unique(
        np.concatenate([log.table(f"/motor/{m}/state")["log_time_ns"].to_numpy() for m in "AD"])
    )
    assert np.isin(times, replies).all()
    bins = times // 10_000_000
    assert len(np.unique(bins)) == len(bins)
    first_geometry = int(log.table("/protocol/geometry")["log_time_ns"].iloc[0])
    reply_bins = np.unique(replies[replies >= first_geometry] // 10_000_000)
    assert set(reply_bins[1:]) <= set(bins)


def test_links_are_strips_in_the_paper_colours(rebuilt):
    colours = rebuilt.rrd.static(paths.LEG_LINKS, "LineStrips2D:colors")[0]
    assert colours == [rgba(LINK_COLOURS[name]) for name in LINK_ORDER]
    assert rebuilt.rrd.static(paths.LEG_LINKS, "LineStrips2D:labels")[0] == list(LINK_ORDER)
    t, strips = rebuilt.rrd.rows(paths.LEG_LINKS, "LineStrips2D:strips")[100]
    joints = dict(rebuilt.rrd.rows(paths.LEG_JOINTS, "Points2D:positions"))[t]
    n, a, d, b, c, e = strips
    np.testing.assert_allclose(n, [[0.0, 0.0], [0.1, 0.0]], atol=1e-9)  # N: A_o to D_o
    np.testing.assert_allclose(d[1], joints[3], atol=1e-7)  # D ends at C_o
    np.testing.assert_allclose(a[0], [0.0, 0.0], atol=1e-9)  # A starts at A_o
    np.testing.assert_allclose(a[1], joints[2], atol=1e-7)  # and ends at B_o
    np.testing.assert_allclose(b[1], c[1], atol=1e-6)  # B and C meet at E_o
    np.testing.assert_allclose(e[1], foot_at(rebuilt.log, t), atol=1e-6)  # E ends at the foot


def test_leg_space_is_flipped_so_the_foot_hangs_below(rebuilt):
    assert rebuilt.rrd.static(paths.LEG, "Transform3D:scale") == [[[1.0, -1.0, 1.0]]]


def test_predicted_force_arrow_starts_at_the_predicted_pose_foot(rebuilt):
    log = rebuilt.log
    table = log.table("/model/prediction")
    origins = dict(rebuilt.rrd.rows(paths.FORCE_PREDICTED, "Arrows2D:origins"))
    vectors = dict(rebuilt.rrd.rows(paths.FORCE_PREDICTED, "Arrows2D:vectors"))
    from benchrig.model import forward_kinematics

    for _, row in table.iloc[[0, -1]].iterrows():
        t = int(row["log_time_ns"])
        lengths = geometry_at(log, t)
        foot = forward_kinematics(lengths, row["q_a_rad"], row["q_d_rad"]).foot
        np.testing.assert_allclose(origins[t][0], foot, atol=1e-6)
        np.testing.assert_allclose(
            vectors[t][0], [row["fx_n"] * ARROW_M_PER_N, row["fy_n"] * ARROW_M_PER_N], rtol=1e-6
        )


def test_measured_force_arrow_points_along_x_with_the_scale_sign(rebuilt):
    log = rebuilt.log
    sign = float(log.metadata["model"]["scale_sign"])
    assert sign == -1.0
    table = log.table("/scale/sample")
    origins = dict(rebuilt.rrd.rows(paths.FORCE_MEASURED, "Arrows2D:origins"))
    vectors = dict(r for r in rebuilt.rrd.rows(paths.FORCE_MEASURED, "Arrows2D:vectors") if r[1])
    assert sorted(vectors) == table["log_time_ns"].tolist()
    row = table.iloc[len(table) // 2]
    t = int(row["log_time_ns"])
    np.testing.assert_allclose(
        vectors[t][0], [sign * row["force_n"] * ARROW_M_PER_N, 0.0], rtol=1e-6
    )
    np.testing.assert_allclose(origins[t][0], foot_at(log, t), atol=1e-6)


def values(rows):
    """(time, value) of the rows that hold a value (empty rows break the plotted line)."""
    return [(t, v[0]) for t, v in rows if v]


def test_motor_series_are_the_logged_columns(rebuilt):
    log = rebuilt.log
    state = log.table("/motor/D/state")
    command = log.table("/motor/D/command")
    reported = rebuilt.rrd.rows(paths.motor("D", "current/reported"), "Scalars:scalars")
    assert [v[0] for _, v in reported] == state["current_a"].tolist()
    commanded = rebuilt.rrd.rows(paths.motor("D", "current/commanded"), "Scalars:scalars")
    with_current = command[command["current_a"].notna()]
    assert len(with_current) > 100
    assert values(commanded) == list(
        zip(with_current["log_time_ns"], with_current["current_a"], strict=True)
    )
    torque = rebuilt.rrd.rows(paths.motor("D", "torque/commanded"), "Scalars:scalars")
    mode_frames = command["kind"].isin(["enable", "disable", "zero"])
    assert len(values(torque)) == len(command) - int(mode_frames.sum())
    temperature = rebuilt.rrd.rows(paths.motor("A", "temperature"), "Scalars:scalars")
    assert [v[0] for _, v in temperature] == log.table("/motor/A/state")["temperature_c"].tolist()


def test_commanded_joint_angle_goes_through_the_calibration(rebuilt):
    log = rebuilt.log
    calibration = json.loads(log.metadata["model"]["calibration"])["D"]
    command = log.table("/motor/D/command")
    positioned = command[(command["kp"] > 0) & ~command["kind"].isin(["enable", "disable"])]
    rows = rebuilt.rrd.rows(paths.motor("D", "joint_angle/commanded"), "Scalars:scalars")
    assert len(values(rows)) == len(positioned) > 100
    row = positioned.iloc[len(positioned) // 2]
    expected = calibration["offset_rad"] + calibration["direction"] * row["position_rad"]
    assert dict(values(rows))[int(row["log_time_ns"])] == pytest.approx(expected, abs=1e-12)


def test_the_commanded_current_line_breaks_where_current_commands_stop(rebuilt):
    command = rebuilt.log.table("/motor/A/command")
    has = command["current_a"].notna().to_numpy()
    stops = command["log_time_ns"].to_numpy()[1:][has[:-1] & ~has[1:]]
    rows = rebuilt.rrd.rows(paths.motor("A", "current/commanded"), "Scalars:scalars")
    breaks = [t for t, v in rows if not v]
    assert len(stops) == 2 and breaks == stops.tolist()


def test_command_kind_lane_marks_each_change_once(rebuilt):
    command = rebuilt.log.table("/motor/A/command")
    kinds = command["kind"].tolist()
    changes = [k for i, k in enumerate(kinds) if i == 0 or k != kinds[i - 1]]
    rows = rebuilt.rrd.rows(paths.motor("A", "mode"), "StateChange:state")
    assert [v[0] for _, v in rows] == changes


def test_step_lane_holds_each_step_from_start_to_end(rebuilt):
    steps = rebuilt.log.table("/protocol/step")
    rows = rebuilt.rrd.rows(paths.STEP_LANE, "StateChange:state")
    assert len(rows) == len(steps)
    for (t, state), (_, step) in zip(rows, steps.iterrows(), strict=True):
        assert t == step["log_time_ns"]
        expected = f"{step['kind']}: {step['label']}" if step["event"] == "start" else ""
        assert state == [expected]


def test_repeat_lane_and_configuration_lane(rebuilt):
    repeats = [v[0] for _, v in rebuilt.rrd.rows(paths.REPEAT_LANE, "StateChange:state")]
    assert repeats == ["repeat 1", "repeat 2", "", "repeat 1", "repeat 2"]
    configs = [v[0] for _, v in rebuilt.rrd.rows(paths.CONFIGURATION_LANE, "StateChange:state")]
    assert configs == ["baseline", "elongated-N"]


def test_prompt_lane_spans_the_wait_from_step_start_to_answer(rebuilt):
    log = rebuilt.log
    prompts = log.table("/protocol/prompt")
    starts = log.table("/protocol/step")
    starts = starts[starts["event"] == "start"]["log_time_ns"].to_numpy()
    rows = rebuilt.rrd.rows(paths.PROMPT_LANE, "StateChange:state")
    assert len(rows) == 2 * len(prompts)
    (t_open, state), (t_close, closed) = rows[0], rows[1]
    first = prompts.iloc[0]
    assert state == [first["text"]] and closed == [""]
    assert t_close == first["log_time_ns"]
    assert t_open == starts[starts <= t_close].max()


def test_foot_target_is_the_planned_pose_at_the_pose_step(rebuilt):
    log = rebuilt.log
    plan = json.loads(log.attachments["plan.json"].data)
    poses = {
        s["index"]: s["params"]["pose"]["foot_m"] for s in plan["steps"] if s["kind"] == "pose"
    }
    steps = log.table("/protocol/step")
    started = steps[(steps["event"] == "start") & (steps["kind"] == "pose")]
    rows = dict(r for r in rebuilt.rrd.rows(paths.FOOT_TARGET, "Points2D:positions") if r[1])
    assert len(rows) == len(started) == 2
    for _, step in started.iterrows():
        np.testing.assert_allclose(
            rows[int(step["log_time_ns"])][0], poses[step["index"]], atol=1e-7
        )


def test_forces_clear_when_the_foot_is_released_and_targets_when_geometry_changes(rebuilt):
    steps = rebuilt.log.table("/protocol/step")
    starts = steps[steps["event"] == "start"]
    clearing = starts[starts["kind"].isin(["release", "set_geometry", "pose"])]
    for entity in (paths.FORCE_PREDICTED, paths.FORCE_MEASURED):
        rows = rebuilt.rrd.rows(entity, "Arrows2D:vectors")
        assert [t for t, v in rows if not v] == clearing["log_time_ns"].tolist()
    geometry = starts[starts["kind"] == "set_geometry"]["log_time_ns"].tolist()
    targets = rebuilt.rrd.rows(paths.FOOT_TARGET, "Points2D:positions")
    assert [t for t, v in targets if not v] == geometry
    # After a release, the latest arrow row in effect is the empty one: nothing is drawn.
    release = int(starts[starts["kind"] == "release"]["log_time_ns"].iloc[0])
    in_effect = [
        v for t, v in rebuilt.rrd.rows(paths.FORCE_PREDICTED, "Arrows2D:vectors") if t <= release
    ]
    assert in_effect[-1] == [] and in_effect[-2] != []


def test_workspace_map_and_outline_per_configuration(rebuilt):
    log = rebuilt.log
    geometry = log.table("/protocol/geometry")
    images = rebuilt.rrd.rows(paths.WORKSPACE_MAP, "Image:format")
    translations = dict(rebuilt.rrd.rows(paths.WORKSPACE_MAP, "Transform3D:translation"))
    outlines = dict(rebuilt.rrd.rows(paths.WORKSPACE_OUTLINE, "LineStrips2D:strips"))
    assert [t for t, _ in images] == geometry["log_time_ns"].tolist()
    for t, image_format in images:
        grid = workspace(geometry_at(log, t), 0.001)
        fmt = image_format[0]
        assert (fmt["height"], fmt["width"]) == grid.usable.shape
        np.testing.assert_allclose(
            translations[t][0], [grid.xs[0] - 0.0005, grid.ys[0] - 0.0005, 0.0], atol=1e-7
        )
        # The outline encloses the usable area (shoelace area within 2 % of the grid's).
        area = sum(
            0.5 * abs(float(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))
            for x, y in (np.asarray(s).T for s in outlines[t])
        )
        assert area == pytest.approx(grid.area_m2, rel=0.02)


def test_text_logs_tell_steps_prompts_events_and_the_run(rebuilt):
    protocol = [v[0] for _, v in rebuilt.rrd.rows(paths.LOG_PROTOCOL, "TextLog:text")]
    assert any(text.startswith("> step 0 set_geometry") for text in protocol)
    assert any(text.startswith("? Clamp the foot to the rail -> clamped") for text in protocol)
    assert any("usable workspace 0.0902 m²" in text for text in protocol)
    events = rebuilt.rrd.rows(paths.LOG_EVENTS, "TextLog:level")
    assert [v[0] for _, v in events] == ["WARN", "WARN"]  # the two missed replies
    run = [v[0] for _, v in rebuilt.rrd.rows(paths.LOG_RUN, "TextLog:text")]
    assert run == [
        "run started: quick_pull on simulated rig simulated-bench",
        "run completed: all steps done",
    ]


def test_a_log_cut_short_rebuilds_up_to_its_last_chunk(tmp_path):
    out = tmp_path / "cut.rrd"
    result = rebuild_from_log(TRUNCATED_LOG, save=out)
    assert out.exists() and result.rows_sent > 1000
    from benchrig.viz import read_rrd

    contents = read_rrd(out)
    assert paths.LOG_RUN in contents.entities  # started, never ended
    assert len(contents.rows(paths.LOG_RUN, "TextLog:text")) == 1


def test_rebuild_needs_an_output_and_a_readable_log(tmp_path):
    from benchrig.errors import LogError
    from benchrig.viz import ViewerError

    with pytest.raises(ViewerError, match="nothing to send to"):
        rebuild_from_log(PASS_LOG)
    with pytest.raises(LogError, match="no such log file"):
        rebuild_from_log(tmp_path / "missing.mcap", save=tmp_path / "x.rrd")
    assert not list(tmp_path.iterdir())


def test_timestamps_are_nanoseconds_not_seconds(rebuilt):
    t, _ = rebuilt.rrd.rows(paths.SCALE_MEASURED, "Scalars:scalars")[0]
    assert t == int(rebuilt.log.table("/scale/sample")["log_time_ns"].iloc[0])
    assert 1.7e18 < t < 2.0e18 and not math.isclose(t, t / 1e9)

"""The two column sources agree on every field of the fixture log; context and style."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchrig.plots import LINK_COLOURS
from benchrig.viz import RunContext
from benchrig.viz.columns import FrameColumns, RowColumns, flatten
from benchrig.viz.style import LINK_RGB, colour_range, heat_colours


def test_live_rows_and_log_tables_give_the_same_columns(pass_log):
    for topic in pass_log.topics:
        if topic.startswith("/can/"):
            continue
        frame = pass_log.table(topic)
        messages = [flatten(m) for m in pass_log.messages(topic)]
        rows = RowColumns(frame["log_time_ns"].tolist(), messages)
        table = FrameColumns(frame)
        assert rows.times_ns.tolist() == table.times_ns.tolist()
        fields = {k for m in messages for k in m}
        for field in fields:
            values = [m.get(field) for m in messages if m.get(field) is not None]
            if values and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in values
            ):
                np.testing.assert_array_equal(rows.num(field), table.num(field), err_msg=field)
            elif values and all(isinstance(v, bool) for v in values):
                assert rows.flag(field) == table.flag(field), field
            else:
                assert rows.text(field) == table.text(field), (topic, field)


def test_missing_fields_are_nan_and_none():
    rows = RowColumns([1, 2], [{"a": 1.5, "s": "x", "b": True}, {"a": None}])
    np.testing.assert_array_equal(rows.num("a"), [1.5, np.nan])
    assert math.isnan(rows.num("absent")[0])
    assert rows.text("s") == ["x", None]
    assert rows.flag("b") == [True, None]
    with pytest.raises(ValueError, match="2 times for 1 messages"):
        RowColumns([1, 2], [{}])


def test_flatten_matches_the_tables_dotted_columns():
    assert flatten({"configuration": "b", "lengths_m": {"A": 0.1, "N": 0.2}}) == {
        "configuration": "b",
        "lengths_m.A": 0.1,
        "lengths_m.N": 0.2,
    }


def test_context_from_the_log_matches_the_plan(pass_log):
    from_log = RunContext.from_log(pass_log)
    plan = json.loads(pass_log.attachments["plan.json"].data)
    assert from_log == RunContext.from_plan(plan)
    assert from_log.scale_sign == -1.0
    assert from_log.calibration["D"].direction == -1.0
    assert set(from_log.configurations) == {"baseline", "elongated-N"}
    assert from_log.configurations["elongated-N"].N == pytest.approx(0.2)
    assert from_log.targets[1].foot_m == pytest.approx((0.048, -0.142))


def test_context_without_a_plan_falls_back_to_the_metadata(pass_log, monkeypatch):
    monkeypatch.delitem(pass_log.attachments, "plan.json")
    context = RunContext.from_log(pass_log)
    assert context.scale_sign == -1.0
    assert context.calibration["A"].offset_rad == pytest.approx(-math.pi / 2)
    assert set(context.configurations) == {"baseline", "elongated-N"}
    assert context.targets == {}
    assert RunContext.from_plan(None) == RunContext()


def test_link_colours_are_the_papers():
    assert LINK_RGB["A"] == (0xD6, 0x27, 0x28)
    assert {k: "#{:02x}{:02x}{:02x}".format(*v) for k, v in LINK_RGB.items()} == LINK_COLOURS


def test_heat_colours_are_transparent_outside_and_ordered_inside():
    values = np.array([[np.nan, 0.0, 5.0, 10.0]])
    rgba = heat_colours(values, 0.0, 10.0)
    assert rgba.shape == (1, 4, 4) and rgba.dtype == np.uint8
    assert rgba[0, 0, 3] == 0 and (rgba[0, 1:, 3] > 0).all()
    assert tuple(rgba[0, 1, :3]) == (0x44, 0x01, 0x54)  # viridis low end
    assert tuple(rgba[0, 3, :3]) == (0xFD, 0xE7, 0x25)  # viridis high end
    assert colour_range(np.array([np.nan, np.nan])) == (0.0, 1.0)

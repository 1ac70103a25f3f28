"""``BenchLog.columns``: the rows and values of ``BenchLog.table`` as numpy, without pandas."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from recordkit import Truth

from benchrig.record import open_log
from benchrig.record.columns import from_numpy, to_numpy

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = ROOT / "fixtures" / "logs" / "quick_pull_pass.mcap"


def _plain(value: object) -> object:
    """A DataFrame cell as the Python value ``Columns`` gives (None for any missing value)."""
    if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
        return None
    return value.item() if isinstance(value, np.generic) else value


@pytest.mark.parametrize("log_path", ["run_log", "fixture"])
def test_every_topic_has_the_rows_and_values_of_its_dataframe(
    log_path: str, request: pytest.FixtureRequest
) -> None:
    path = FIXTURE if log_path == "fixture" else request.getfixturevalue(log_path).path
    log = open_log(path)
    for topic in log.topics:
        frame, columns = log.table(topic), log.columns(topic)
        assert list(columns.names) == list(frame.columns), topic
        assert len(columns) == len(frame), topic
        for name in columns.names:
            want = [_plain(v) for v in frame[name].astype(object).tolist()]
            have = [_plain(v) for v in columns.column(name).tolist()]
            assert have == want, (topic, name)
        if "log_time_ns" in frame and len(frame):
            assert np.array_equal(columns.log_time_ns, frame["log_time_ns"].to_numpy())


def test_rows_between_and_masks_select_the_same_rows_as_pandas(run_log: Truth) -> None:
    log = open_log(run_log.path)
    topic = max(log.topics, key=lambda t: log.channels[t].message_count)
    frame, columns = log.table(topic), log.columns(topic)
    times = columns.log_time_ns
    lo, hi = int(times[len(times) // 4]), int(times[len(times) // 2])
    inside = columns.between(lo, hi)
    want = frame[(frame["log_time_ns"] >= lo) & (frame["log_time_ns"] <= hi)]
    assert np.array_equal(inside.log_time_ns, want["log_time_ns"].to_numpy())
    odd = inside.rows(inside.ints("sequence") % 2 == 1)
    odd_rows = want[want["sequence"] % 2 == 1]
    assert len(odd) == len(odd_rows) > 0
    assert np.array_equal(odd.log_time_ns, odd_rows["log_time_ns"].to_numpy())
    assert not odd.equals("no such column", 1).any()
    assert np.isnan(odd.floats("no such column")).all()


def test_arrow_and_numpy_convert_both_ways_with_missing_values() -> None:
    assert np.array_equal(to_numpy(pa.array([1.5, None, 3.0])), [1.5, np.nan, 3.0], equal_nan=True)
    exact = 1_765_870_291_123_456_789  # a float would round it
    assert to_numpy(pa.array([exact, None])).tolist() == [exact, None]
    assert to_numpy(pa.array([exact, 2])).tolist() == [exact, 2]
    assert to_numpy(pa.array([True, False, True, True] * 3).slice(5, 4)).tolist() == [
        False,
        True,
        True,
        True,
    ]
    assert to_numpy(pa.array(["a", None])).tolist() == ["a", None]
    chunked = pa.chunked_array(
        [pa.array([1, 2, 3], pa.int32()).slice(1), pa.array([7], pa.int32())]
    )
    assert to_numpy(chunked).tolist() == [2, 3, 7]
    for values in (np.array([3, -4], np.int64), np.array([True, False, True]), np.array([0.5])):
        assert from_numpy(values).to_pylist() == values.tolist()


def test_a_report_reads_and_judges_its_log_without_pandas() -> None:
    code = (
        "import sys\n"
        "from benchrig.report import build_report, write_report\n"
        f"report = build_report([{str(FIXTURE)!r}])\n"
        "assert report.runs[0].configurations, 'nothing judged'\n"
        "print('pandas' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"

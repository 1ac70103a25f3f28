"""A pass over every table (an export) holds one table at a time: nothing it built stays cached,
and a table built without the cache is the same table."""

from __future__ import annotations

import pandas as pd

from benchrig.record import export, open_log


def test_an_export_leaves_no_table_behind_and_uncached_tables_are_the_same(run_log, tmp_path):
    log = open_log(run_log.path)
    cached_before = set(log._frames)  # what opening needed (the integrity check's events)
    export(log, "parquet", tmp_path / "out")
    assert set(log._frames) == cached_before
    for topic in log.topics:
        pd.testing.assert_frame_equal(log.table(topic, cache=False), log.table(topic))
    assert set(log._frames) == set(log.topics)

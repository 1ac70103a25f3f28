"""Reading in bounded memory: with a chunk budget smaller than the log, the tables are the same
as with the whole log held decompressed, the chunks let go are decompressed again, and no more
than the budget (or one chunk) stays held."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from benchrig.record import open_log

FIXTURE = Path(__file__).resolve().parents[2] / "fixtures" / "logs" / "quick_pull_pass.mcap"


def test_a_small_budget_reads_the_same_tables_again_from_the_file():
    whole = open_log(FIXTURE)
    chunks = whole.scan.chunks
    assert len(chunks) > 3  # a log of several chunks, or nothing is let go
    largest = max(chunk.uncompressed_bytes for chunk in chunks)
    small = open_log(FIXTURE, cache_bytes=1)
    assert small.scan.cache.held_bytes <= largest  # only the last chunk located is held
    assert small.integrity.to_dict() == whole.integrity.to_dict()
    for topic in whole.topics:
        pd.testing.assert_frame_equal(small.table(topic, cache=False), whole.table(topic))
    assert small.scan.cache.decompressed >= len(chunks)
    assert whole.scan.cache.decompressed == 0  # the default budget holds this log whole
    assert small.scan.cache.held_bytes <= largest
    raw = [m for topic in whole.topics for m in whole.iter_raw(topic)]
    assert [m for topic in small.topics for m in small.iter_raw(topic)] == raw

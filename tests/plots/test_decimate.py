"""M4 decimation keeps, per pixel column, what the eye would see of all the samples."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from benchrig.plots.decimate import m4, m4_indices

VALUES = st.one_of(st.floats(min_value=-1e6, max_value=1e6), st.just(float("nan")))


@settings(max_examples=60, deadline=None)
@given(
    steps=arrays(np.float64, st.integers(2, 3000), elements=st.floats(0.0, 5.0)),
    data=st.data(),
    columns=st.integers(1, 120),
)
def test_every_column_keeps_its_first_last_lowest_and_highest(steps, data, columns) -> None:
    t = np.cumsum(steps)
    y = data.draw(arrays(np.float64, len(t), elements=VALUES))
    lo, hi = float(t[0]), float(t[-1])
    keep = m4_indices(t, y, lo, hi, columns)
    assert np.all(np.diff(keep) > 0)  # in order, no repeats
    if len(t) <= 4 * columns or hi <= lo:
        assert len(keep) == len(t)
        return
    nan = np.isnan(y)
    assert len(keep) <= 4 * columns + nan.sum()
    assert set(np.flatnonzero(nan)) <= set(keep.tolist())  # gaps stay gaps
    with np.errstate(over="ignore"):  # a subnormal span: the fraction saturates at the edge
        fraction = np.clip((t - lo) / (hi - lo), 0.0, 1.0)
    column = np.minimum((fraction * columns).astype(np.int64), columns - 1)
    kept = np.zeros(len(t), dtype=bool)
    kept[keep] = True
    for c in np.unique(column):
        inside = np.flatnonzero(column == c)
        assert kept[inside[0]] and kept[inside[-1]]
        finite = inside[~nan[inside]]
        if len(finite):
            shown = finite[kept[finite]]
            assert y[shown].min() == y[finite].min()
            assert y[shown].max() == y[finite].max()


def test_a_spike_between_two_samples_of_a_stride_survives() -> None:
    t = np.linspace(0.0, 10.0, 100_001)
    y = np.zeros_like(t)
    y[50_003] = 7.5  # one sample: a stride of 100 would step over it
    td, yd = m4(t, y, 0.0, 10.0, 800)
    assert len(td) <= 4 * 800
    assert yd.max() == 7.5 and td[np.argmax(yd)] == t[50_003]
    assert td[0] == 0.0 and td[-1] == 10.0


def test_unordered_times_are_left_whole() -> None:
    t = np.array([0.0, 2.0, 1.0] * 100)
    y = np.arange(300.0)
    assert len(m4_indices(t, y, 0.0, 2.0, 10)) == 300

"""Time series drawn at the resolution they are seen: M4 decimation to the pixel width.

For every pixel column the first, last, lowest and highest sample are kept (M4, Jugel et al.,
VLDB 2014), which draws the same line as all the samples at that width: every spike, every
step, every gap. NaN samples are kept too, so a gap in the data stays a gap in the line.
"""

from __future__ import annotations

import numpy as np


def m4_indices(t: np.ndarray, y: np.ndarray, t_lo: float, t_hi: float, columns: int) -> np.ndarray:
    """Indices of the samples to draw of ``(t, y)`` over ``[t_lo, t_hi]`` in ``columns`` pixels.

    ``t`` must be non-decreasing (else every index is returned); samples outside the span go to
    the edge columns. At most four samples per column plus the NaN samples are kept, in order.
    """
    count = len(t)
    if count != len(y):
        raise ValueError(f"t has {count} samples and y {len(y)}")
    every = np.arange(count)
    span = t_hi - t_lo
    if count <= 4 * columns or columns < 1 or not span > 0 or np.any(np.diff(t) < 0):
        return every
    with np.errstate(over="ignore"):  # a tiny span overflows to inf, clipped to the edge
        fraction = np.clip((t - t_lo) / span, 0.0, 1.0)
    column = np.minimum((fraction * columns).astype(np.int64), columns - 1)
    first = np.flatnonzero(np.concatenate(([True], column[1:] != column[:-1])))
    last = np.concatenate((first[1:], [count])) - 1
    nan = np.isnan(y)
    lowest = _first_extreme(np.where(nan, np.inf, y), first, np.minimum)
    highest = _first_extreme(np.where(nan, -np.inf, y), first, np.maximum)
    keep = np.concatenate((first, last, lowest, highest, np.flatnonzero(nan)))
    return np.unique(keep)


def m4(
    t: np.ndarray, y: np.ndarray, t_lo: float, t_hi: float, columns: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` decimated with ``m4_indices``."""
    keep = m4_indices(t, y, t_lo, t_hi, columns)
    return t[keep], y[keep]


def _first_extreme(values: np.ndarray, starts: np.ndarray, reduce: np.ufunc) -> np.ndarray:
    """Per run ``values[starts[i]:starts[i + 1]]``, the index of its first extreme value."""
    extremes = reduce.reduceat(values, starts)
    lengths = np.diff(np.concatenate((starts, [len(values)])))
    hit = values == np.repeat(extremes, lengths)
    run = np.repeat(np.arange(len(starts)), lengths)
    # The first hit of each run: hits ordered by (run, position); take each run's first.
    positions = np.flatnonzero(hit)
    runs = run[positions]
    firsts: np.ndarray = positions[np.concatenate(([True], runs[1:] != runs[:-1]))]
    return firsts

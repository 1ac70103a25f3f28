"""One topic's messages as columns, whether they come live (dicts) or from a log (a DataFrame).

The translation layer reads messages only through ``Columns``: ``times_ns`` and typed accessors
that turn a missing or null field into NaN (numbers) or None (text, flags). ``RowColumns`` wraps
the dicts a live sink buffered, ``FrameColumns`` a ``BenchLog`` table; both give the same arrays
for the same messages, which is what keeps a live recording and a rebuilt one identical.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
import pandas as pd
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class Columns(Protocol):
    """Messages of one topic in log-time order: their times and typed field columns."""

    @property
    def times_ns(self) -> IntArray:
        """Log time of each message, ns since the UNIX epoch."""
        ...

    def __len__(self) -> int:
        """Number of messages."""
        ...

    def num(self, name: str) -> FloatArray:
        """A numeric field as float64; NaN where it is missing or null."""
        ...

    def text(self, name: str) -> list[str | None]:
        """A text field; None where it is missing or null."""
        ...

    def flag(self, name: str) -> list[bool | None]:
        """A boolean field; None where it is missing or null."""
        ...


def flatten(message: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested objects become ``parent.child`` keys, as in the log's tables."""
    flat: dict[str, Any] = {}
    for key, value in message.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def _as_float(value: Any) -> float:
    if value is None or isinstance(value, str):
        return math.nan
    return float(value)


class RowColumns:
    """Columns over buffered live messages (already flattened dicts, in log-time order)."""

    def __init__(self, times_ns: Sequence[int], rows: Sequence[Mapping[str, Any]]) -> None:
        if len(times_ns) != len(rows):
            raise ValueError(f"{len(times_ns)} times for {len(rows)} messages")
        self._times = np.asarray(times_ns, dtype=np.int64)
        self._rows = rows

    @property
    def times_ns(self) -> IntArray:
        """Log time of each message, ns."""
        return self._times

    def __len__(self) -> int:
        return len(self._rows)

    def num(self, name: str) -> FloatArray:
        """A numeric field as float64 (NaN for null)."""
        return np.fromiter(
            (_as_float(row.get(name)) for row in self._rows),
            dtype=np.float64,
            count=len(self._rows),
        )

    def text(self, name: str) -> list[str | None]:
        """A text field (None for null)."""
        return [None if (v := row.get(name)) is None else str(v) for row in self._rows]

    def flag(self, name: str) -> list[bool | None]:
        """A boolean field (None for null)."""
        return [None if (v := row.get(name)) is None else bool(v) for row in self._rows]


class FrameColumns:
    """Columns over one table of ``BenchLog.table(topic)`` (already sorted by log time)."""

    def __init__(self, frame: pd.DataFrame) -> None:
        self._frame = frame
        self._times: IntArray = np.asarray(frame["log_time_ns"].to_numpy(), dtype=np.int64)

    @property
    def times_ns(self) -> IntArray:
        """Log time of each message, ns."""
        return self._times

    def __len__(self) -> int:
        return len(self._frame)

    def num(self, name: str) -> FloatArray:
        """A numeric field as float64 (NaN for null or a column the log does not have)."""
        if name not in self._frame:
            return np.full(len(self._frame), np.nan)
        column = self._frame[name]
        if column.dtype == object or pd.api.types.is_string_dtype(column.dtype):
            return np.fromiter(
                (_as_float(None if pd.isna(v) else v) for v in column),
                dtype=np.float64,
                count=len(column),
            )
        return np.asarray(column.to_numpy(dtype=np.float64, na_value=np.nan), dtype=np.float64)

    def text(self, name: str) -> list[str | None]:
        """A text field (None for null or a missing column)."""
        if name not in self._frame:
            return [None] * len(self._frame)
        return [None if _missing(v) else str(v) for v in self._frame[name].tolist()]

    def flag(self, name: str) -> list[bool | None]:
        """A boolean field (None for null or a missing column)."""
        if name not in self._frame:
            return [None] * len(self._frame)
        return [None if _missing(v) else bool(v) for v in self._frame[name].tolist()]


def _missing(value: Any) -> bool:
    if value is None or value is pd.NA:
        return True
    return isinstance(value, float) and math.isnan(value)

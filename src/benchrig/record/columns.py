"""One channel as plain numpy columns: what a reader that does not need pandas reads.

``BenchLog.columns(topic)`` gives the same rows and column names as ``BenchLog.table(topic)``
(log-time order, nested objects as ``parent.child``, ``log_time_ns``, ``publish_time_ns`` and
``sequence``) without building a DataFrame, so that ``benchrig report`` does not import pandas
(a quarter of a second of its start). Each column is converted from Arrow on first use.
Missing values: NaN in ``floats``, None in ``objects``; integers with a missing value are
Python ints and None in an object array (a float would round nanosecond times).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pyarrow as pa


def _fixed_width(array: pa.Array) -> np.ndarray:
    """A numeric or boolean Arrow array's values, read from its buffers (Arrow's
    ``to_numpy`` imports pandas); missing values hold whatever the buffer has there."""
    data = array.buffers()[1]
    n, offset = len(array), array.offset
    if data is None or n == 0:
        return np.zeros(n, dtype=bool if pa.types.is_boolean(array.type) else np.float64)
    if pa.types.is_boolean(array.type):
        bits = np.unpackbits(np.frombuffer(data, dtype=np.uint8), bitorder="little")
        return bits[offset : offset + n].astype(bool)
    kind = array.type
    code = "f" if pa.types.is_floating(kind) else "i" if pa.types.is_signed_integer(kind) else "u"
    values = np.frombuffer(data, dtype=np.dtype(f"<{code}{kind.bit_width // 8}"))
    return values[offset : offset + n]


def _valid(array: pa.Array) -> np.ndarray:
    """Where an Arrow array holds a value."""
    bitmap = array.buffers()[0]
    n, offset = len(array), array.offset
    if bitmap is None or not array.null_count:
        return np.ones(n, dtype=bool)
    bits = np.unpackbits(np.frombuffer(bitmap, dtype=np.uint8), bitorder="little")
    return bits[offset : offset + n].astype(bool)


def to_numpy(column: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """An Arrow column as numpy without pandas: floats as float64 (missing: NaN), integers
    as int64 and booleans as bool where none is missing, anything else as Python objects
    (None where missing)."""
    kind = column.type
    numeric = pa.types.is_floating(kind) or pa.types.is_integer(kind)
    if not (numeric or pa.types.is_boolean(kind)) or (
        column.null_count and not pa.types.is_floating(kind)
    ):
        found = np.empty(len(column), dtype=object)
        found[:] = column.to_pylist()
        return found
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    target = np.float64 if pa.types.is_floating(kind) else np.int64 if numeric else bool
    parts = []
    for chunk in chunks:
        values = _fixed_width(chunk).astype(target)
        if chunk.null_count:
            values[~_valid(chunk)] = np.nan
        parts.append(values)
    return np.concatenate(parts) if parts else np.empty(0, dtype=target)


def from_numpy(values: np.ndarray) -> pa.Array:
    """A numpy column of numbers or booleans as an Arrow array, without pandas (which
    ``pyarrow.array`` imports to look for pandas types)."""
    values = np.ascontiguousarray(values)
    if values.dtype == bool:
        bits = np.packbits(values, bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), len(values), [None, pa.py_buffer(bits)])
    kind = pa.from_numpy_dtype(values.dtype)
    return pa.Array.from_buffers(kind, len(values), [None, pa.py_buffer(values)])


def empty_table(schema: pa.Schema) -> pa.Table:
    """A table of no rows with ``schema`` (``Schema.empty_table`` imports pandas)."""
    return pa.Table.from_arrays([pa.nulls(0, item.type) for item in schema], schema=schema)


class Columns:
    """The rows of one channel as numpy columns; ``rows``/``between`` give a subset of them
    (sharing the columns converted so far)."""

    def __init__(
        self,
        table: pa.Table,
        meta: Mapping[str, np.ndarray],
        *,
        _full: dict[str, np.ndarray] | None = None,
        _index: slice | np.ndarray | None = None,
    ) -> None:
        self._table = table
        if _full is None:
            _full = dict(meta)
            for values in _full.values():
                values.flags.writeable = False  # shared by every subset of these rows
        self._full = _full
        self._index = _index
        self.names: tuple[str, ...] = (*table.column_names, *meta)
        self._meta_names = tuple(meta)
        times = self._full["log_time_ns"]
        self._length = len(times if _index is None else times[_index])

    def __len__(self) -> int:
        return self._length

    def __contains__(self, name: object) -> bool:
        return name in self.names

    @property
    def empty(self) -> bool:
        """No row."""
        return self._length == 0

    def column(self, name: str) -> np.ndarray:
        """One column (``KeyError`` when the channel has none of that name)."""
        found = self._full.get(name)
        if found is None:
            if name not in self._table.column_names:
                raise KeyError(f"no column {name!r}; columns: {', '.join(self.names)}")
            found = to_numpy(self._table.column(name))
            found.flags.writeable = False  # shared by every subset of these rows
            self._full[name] = found
        return found if self._index is None else found[self._index]

    @property
    def log_time_ns(self) -> np.ndarray:
        """Log times, ns (sorted)."""
        return self.column("log_time_ns")

    def ints(self, name: str) -> np.ndarray:
        """An integer column without missing values as int64."""
        return np.asarray(self.column(name), dtype=np.int64)

    def floats(self, name: str) -> np.ndarray:
        """A numeric column as float64, NaN where a value is missing (all NaN without it)."""
        if name not in self.names:
            return np.full(len(self), np.nan)
        values = self.column(name)
        if values.dtype == object:
            return np.array([np.nan if v is None else v for v in values], dtype=np.float64)
        return np.asarray(values, dtype=np.float64)

    def bools(self, name: str, missing: bool = False) -> np.ndarray:
        """A boolean column, ``missing`` where a value (or the column) is missing."""
        if name not in self.names:
            return np.full(len(self), missing)
        values = self.column(name)
        if values.dtype == object:
            return np.array([missing if v is None else bool(v) for v in values], dtype=bool)
        return np.asarray(values, dtype=bool)

    def objects(self, name: str, fill: object = None) -> list[Any]:
        """A column as Python objects, None where a value is missing (``fill`` for every row
        without the column)."""
        if name not in self.names:
            return [fill] * len(self)
        found: list[Any] = self.column(name).tolist()
        return found

    def equals(self, name: str, value: object) -> np.ndarray:
        """Where the column holds ``value`` (never where it is missing, nor without it)."""
        if name not in self.names:
            return np.zeros(len(self), dtype=bool)
        values = self.column(name)
        if values.dtype == object:
            return np.fromiter((v == value for v in values), dtype=bool, count=len(values))
        return np.asarray(values == value, dtype=bool)

    def rows(self, selection: slice | np.ndarray) -> Columns:
        """The rows of a slice or a boolean mask, in order."""
        index: slice | np.ndarray = selection
        if self._index is not None:
            index = np.arange(self._full["log_time_ns"].shape[0])[self._index][selection]
        meta = {name: self._full[name] for name in self._meta_names}
        return Columns(self._table, meta, _full=self._full, _index=index)

    def between(self, start_ns: int, end_ns: int) -> Columns:
        """The rows logged inside [start_ns, end_ns]."""
        times = self.log_time_ns
        lo = int(np.searchsorted(times, start_ns, side="left"))
        hi = int(np.searchsorted(times, end_ns, side="right"))
        return self.rows(slice(lo, hi))

"""Turn one channel's message blocks into typed columns (a pandas DataFrame), vectorised.

The payloads of a JSON channel are joined into one NDJSON buffer (in C++: an Arrow binary-view
array over the chunks' own bytes, cast to one contiguous binary array) and parsed by
``pyarrow.json`` on its thread pool against an Arrow schema derived from the channel's JSON
schema (fields not in the schema are inferred). Nested objects are flattened to
``parent.child`` columns. The index is the log time (UTC, ns); ``log_time_ns``,
``publish_time_ns`` and ``sequence`` are kept as columns. Payloads that are not
newline-terminated JSON fall back to one ``json.loads`` each. CDR channels are decoded by
``cdr_tables``; the frame around the payload columns is built here for every encoding, as a
DataFrame (``channel_frame``) or as numpy columns (``channel_columns``: pandas not imported).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.json as pa_json

from benchrig.record.chunks import MessageBlock
from benchrig.record.columns import Columns, empty_table

if TYPE_CHECKING:
    import pandas as pd

META_COLUMNS = ("log_time_ns", "publish_time_ns", "sequence")
INDEX_NAME = "log_time"
_NEWLINE = 0x0A
#: Bytes of NDJSON per parse task: big enough to amortise a task, small enough to share out.
_PARSE_BLOCK_BYTES = 4 << 20
#: Decompressed chunk bytes a batch holds at once (its payloads are parsed together).
_BATCH_HELD_BYTES = 32 << 20
#: Arrow's binary-view layout: length, first four bytes, buffer index, offset (16 bytes each).
_VIEW = np.dtype([("length", "<i4"), ("prefix", "<u4"), ("buffer", "<i4"), ("offset", "<i4")])
_VIEW_INLINE_MAX = 12  # shorter values live inside the view itself


class PayloadError(ValueError):
    """A payload that is not the JSON its channel declares."""


def arrow_type(prop: dict[str, Any]) -> pa.DataType | None:
    """The Arrow type of one JSON-schema property (None: leave it to inference)."""
    kinds = prop.get("type")
    if isinstance(kinds, list):
        kinds = [kind for kind in kinds if kind != "null"]
        kinds = kinds[0] if len(kinds) == 1 else None
    if kinds == "number":
        return pa.float64()
    if kinds == "integer":
        return pa.int64()
    if kinds == "boolean":
        return pa.bool_()
    if kinds == "string":
        return pa.string()
    if kinds == "object" and isinstance(prop.get("properties"), dict):
        fields = [
            pa.field(name, child)
            for name, sub in prop["properties"].items()
            if isinstance(sub, dict) and (child := arrow_type(sub)) is not None
        ]
        return pa.struct(fields) if fields else None
    return None


def arrow_schema(json_schema: dict[str, Any] | None) -> pa.Schema | None:
    """An Arrow schema for the typed properties of a JSON schema, or None if it has none."""
    if not json_schema:
        return None
    typed = arrow_type({"type": "object", "properties": json_schema.get("properties") or {}})
    if typed is None:
        return None
    return pa.schema(list(typed))


def _join_payloads(
    used: Sequence[MessageBlock], bufs: Sequence[bytes]
) -> tuple[pa.Buffer, bool, int]:
    """All payloads of blocks with messages, in file order, as one buffer; whether each ends
    in a newline; the longest. ``bufs`` are the blocks' bytes (fetched once)."""
    lengths = [block.end - block.start for block in used]
    longest = max(int(length.max()) for length in lengths)
    terminated = all(
        not np.any(length == 0)
        and bool(np.all(np.frombuffer(buf, dtype=np.uint8)[block.end - 1] == _NEWLINE))
        for block, buf, length in zip(used, bufs, lengths, strict=True)
    )
    if min(int(length.min()) for length in lengths) <= _VIEW_INLINE_MAX:
        joined = b"".join(
            piece for block, buf in zip(used, bufs, strict=True) for piece in _pieces(block, buf)
        )
        return pa.py_buffer(joined), terminated, longest
    views = np.empty(sum(map(len, lengths)), dtype=_VIEW)
    at = 0
    for index, (block, buf, length) in enumerate(zip(used, bufs, lengths, strict=True)):
        part = views[at : at + len(length)]
        part["length"] = length
        part["prefix"] = _prefixes(buf, block.start)
        part["buffer"] = index
        part["offset"] = block.start
        at += len(length)
    array = pa.Array.from_buffers(
        pa.binary_view(),
        len(views),
        [None, pa.py_buffer(views), *(pa.py_buffer(buf) for buf in bufs)],
    )
    contiguous = array.cast(pa.large_binary())
    size = int(np.frombuffer(contiguous.buffers()[1], dtype=np.int64)[len(views)])
    return contiguous.buffers()[2].slice(0, size), terminated, longest


def _prefixes(buf: bytes, starts: np.ndarray) -> np.ndarray:
    """The first four bytes of each value, as the little-endian word a view stores."""
    windows = np.lib.stride_tricks.sliding_window_view(np.frombuffer(buf, dtype=np.uint8), 4)
    prefixes: np.ndarray = windows[starts].view("<u4").reshape(len(starts))
    return prefixes


def _pieces(block: MessageBlock, buf: bytes | None = None) -> list[bytes]:
    data = block.buf if buf is None else buf
    return [
        data[start:end] for start, end in zip(block.start.tolist(), block.end.tolist(), strict=True)
    ]


def _batches(blocks: Sequence[MessageBlock]) -> list[list[MessageBlock]]:
    """The blocks with messages in file order, grouped so that a batch's chunks hold about
    ``_BATCH_HELD_BYTES`` decompressed: that many are held at once, no more."""
    batches: list[list[MessageBlock]] = []
    size = 0
    held: set[int] = set()
    for block in blocks:
        if not len(block.start):
            continue
        if not batches or size + block.held_bytes > _BATCH_HELD_BYTES:
            batches.append([])
            size = 0
            held.clear()
        batches[-1].append(block)
        if block.held_key not in held:
            held.add(block.held_key)
            size += block.held_bytes
    return batches


def _slow_table(blob_pieces: list[bytes]) -> pa.Table:
    """One ``json.loads`` per message: only for payloads NDJSON cannot hold."""
    rows = []
    for index, piece in enumerate(blob_pieces):
        try:
            row = json.loads(piece)
        except ValueError as err:
            raise PayloadError(f"message {index} is not valid JSON ({err})") from err
        if not isinstance(row, dict):
            raise PayloadError(f"message {index} is JSON but not an object")
        rows.append(row)
    try:
        return pa.Table.from_pylist(rows) if rows else pa.table({})
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        pass
    # A field whose type changes from message to message becomes its JSON text.
    names = list(dict.fromkeys(name for row in rows for name in row))
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        try:
            columns[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            columns[name] = pa.array([None if v is None else json.dumps(v) for v in values])
    return pa.table(columns)


def _parse_ndjson(blob: pa.Buffer, schema: pa.Schema | None, longest: int) -> pa.Table:
    read_options = pa_json.ReadOptions(block_size=max(_PARSE_BLOCK_BYTES, 2 * longest + 16))
    parse = pa_json.ParseOptions(explicit_schema=schema, unexpected_field_behavior="infer")
    table = pa_json.read_json(pa.BufferReader(blob), read_options=read_options, parse_options=parse)
    # Inference turns ISO-looking strings into timestamps: read those fields back as strings.
    known = set(schema.names) if schema is not None else set()
    stamped = [f for f in table.schema if pa.types.is_timestamp(f.type) and f.name not in known]
    if stamped:
        fields = list(schema) if schema is not None else []
        fields += [pa.field(f.name, pa.string()) for f in stamped]
        parse = pa_json.ParseOptions(
            explicit_schema=pa.schema(fields), unexpected_field_behavior="infer"
        )
        table = pa_json.read_json(
            pa.BufferReader(blob), read_options=read_options, parse_options=parse
        )
    return table


def payload_table(blocks: Sequence[MessageBlock], json_schema: dict[str, Any] | None) -> pa.Table:
    """The JSON payloads of one channel as an Arrow table, one row per message, file order
    (parsed a batch of chunks at a time, so memory holds one batch's chunks)."""
    batches = _batches(blocks)
    if not batches:
        schema = arrow_schema(json_schema)
        return empty_table(schema) if schema is not None else pa.table({})
    tables = [_batch_table(batch, json_schema) for batch in batches]
    if len(tables) == 1:
        return tables[0]
    try:
        return pa.concat_tables(tables, promote_options="permissive")
    except (pa.ArrowInvalid, pa.ArrowTypeError):  # batches that inferred clashing types
        return _slow_table([piece for block in blocks for piece in _pieces(block)])


def _batch_table(used: Sequence[MessageBlock], json_schema: dict[str, Any] | None) -> pa.Table:
    count = sum(len(block.start) for block in used)
    bufs = [block.buf for block in used]
    blob, terminated, longest = _join_payloads(used, bufs)
    if terminated:
        for schema in (arrow_schema(json_schema), None):
            try:
                table = _parse_ndjson(blob, schema, longest)
            except (pa.ArrowInvalid, pa.ArrowTypeError):
                continue
            if table.num_rows == count:
                return table
    return _slow_table(
        [piece for block, buf in zip(used, bufs, strict=True) for piece in _pieces(block, buf)]
    )


def _flatten(table: pa.Table) -> pa.Table:
    """Nested objects become ``parent.child`` columns, recursively."""
    while any(pa.types.is_struct(column.type) for column in table.columns):
        table = table.flatten()
    return table


def _to_pandas(column: pa.ChunkedArray) -> Any:
    """A column with a pandas type that says what it holds (nullable where it has nulls)."""
    import pandas as pd

    kind = column.type
    if pa.types.is_integer(kind):
        if column.null_count:
            return column.to_pandas(types_mapper={kind: pd.Int64Dtype()}.get).array
        return column.to_numpy().astype(np.int64, copy=False)
    if pa.types.is_boolean(kind):
        if column.null_count:
            return column.to_pandas(types_mapper={kind: pd.BooleanDtype()}.get).array
        return column.to_numpy()
    if pa.types.is_floating(kind):
        return column.to_numpy().astype(np.float64, copy=False)
    if pa.types.is_null(kind):
        return np.full(len(column), None, dtype=object)
    return column.to_pandas().array


def json_table(blocks: Sequence[MessageBlock], json_schema: dict[str, Any] | None) -> pa.Table:
    """A JSON channel's payloads as flat columns (nested objects as ``parent.child``)."""
    return _flatten(payload_table(blocks, json_schema))


def raw_table(blocks: Sequence[MessageBlock]) -> pa.Table:
    """Payloads of an encoding benchrig does not decode, as one ``data`` bytes column."""
    raw = [piece for block in blocks for piece in _pieces(block)]
    return pa.table({"data": pa.array(raw, type=pa.binary())})


def _in_log_order(
    blocks: Sequence[MessageBlock], table: pa.Table
) -> tuple[pa.Table, dict[str, np.ndarray]]:
    """The payload columns (renamed where they clash with a meta column) and the meta columns
    of one channel, rows sorted by log time (stable)."""
    meta = {
        "log_time_ns": _concat([block.log_time for block in blocks]),
        "publish_time_ns": _concat([block.publish_time for block in blocks]),
        "sequence": _concat([block.sequence for block in blocks]),
    }
    log_time = meta["log_time_ns"]
    if len(log_time) > 1 and np.any(np.diff(log_time) < 0):
        order = np.argsort(log_time, kind="stable")
        table = table.take(pa.array(order))
        meta = {name: values[order] for name, values in meta.items()}
    names = [name if name not in META_COLUMNS else f"payload.{name}" for name in table.column_names]
    if names != table.column_names:
        table = table.rename_columns(names)
    return table, meta


def channel_frame(blocks: Sequence[MessageBlock], table: pa.Table) -> pd.DataFrame:
    """One channel as a DataFrame: time index, the payload columns ``table`` holds (one row
    per message of ``blocks``, in their order), then the meta columns."""
    import pandas as pd

    table, meta = _in_log_order(blocks, table)
    columns: dict[str, Any] = {
        name: _to_pandas(column)
        for name, column in zip(table.column_names, table.columns, strict=True)
    }
    columns.update(meta)
    times = meta["log_time_ns"]
    index = pd.DatetimeIndex(times.view("datetime64[ns]"), name=INDEX_NAME).tz_localize("UTC")
    return pd.DataFrame(columns, index=index, copy=False)


def channel_columns(blocks: Sequence[MessageBlock], table: pa.Table) -> Columns:
    """One channel as numpy columns: the rows and columns of ``channel_frame``, no pandas."""
    return Columns(*_in_log_order(blocks, table))


def _concat(parts: list[np.ndarray]) -> np.ndarray:
    if not parts:
        return np.empty(0, dtype=np.int64)
    return np.concatenate(parts).astype(np.int64)

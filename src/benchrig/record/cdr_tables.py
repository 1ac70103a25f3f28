"""A CDR channel's message blocks as one Arrow table, a chunk's messages at a time with numpy.

The fixed-size fields of a flat ros2msg layout (``cdr``) sit at the same offsets in every
payload: one gather of those bytes per chunk, viewed through a structured dtype, gives every
numeric column at once. The variable fields after them are walked column-wise (a length per
message, then the next field's offset), strings and byte sequences are gathered into Arrow
buffers. Every payload is checked: header, lengths inside the message, NUL terminators, UTF-8.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import pyarrow as pa

from benchrig.record.cdr import BYTES, ENCAPSULATION, PRIMITIVES, STRING, CdrLayout
from benchrig.record.chunks import MessageBlock
from benchrig.record.columns import from_numpy
from benchrig.record.tables import PayloadError

_HEADER = len(ENCAPSULATION)
#: Each byte's two hex digits as one little-endian uint16 (one lookup per byte).
_HEX = np.frombuffer(b"".join(b"%02x" % i for i in range(256)), dtype="<u2")
#: Arrow column type of each ros2msg primitive: integers as int64, as JSON logs read them.
_ARROW = {kind: pa.int64() for kind in PRIMITIVES} | {
    "bool": pa.bool_(),
    "float32": pa.float64(),
    "float64": pa.float64(),
}


def _gather(data: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """``width`` bytes at each of ``starts`` (all in bounds), one row each."""
    if width == 0 or not len(starts):
        return np.zeros((len(starts), width), dtype=np.uint8)
    windows = np.lib.stride_tricks.sliding_window_view(data, width)
    rows: np.ndarray = windows[starts]
    return rows


def _spans(data: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The bytes ``data[s:s+n]`` of every span, concatenated (one gather)."""
    longest = int(lengths.max()) if len(lengths) else 0
    if longest == 0:
        return np.empty(0, dtype=np.uint8)
    columns = np.arange(longest)
    index = np.minimum(starts[:, None] + columns, len(data) - 1)
    flat: np.ndarray = data[index][columns < lengths[:, None]]
    return flat


def _text_array(flat: np.ndarray, lengths: np.ndarray, hexed: bool) -> pa.Array:
    """Concatenated spans as an Arrow string array (UTF-8 checked), or as lower-case hex."""
    if hexed:
        flat = _HEX[flat].view(np.uint8)
        lengths = lengths * 2
    offsets = np.zeros(len(lengths) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    kind = pa.large_string() if hexed else pa.large_binary()
    array = pa.Array.from_buffers(
        kind, len(lengths), [None, pa.py_buffer(offsets), pa.py_buffer(flat)]
    )
    if hexed:
        return array
    try:
        return array.cast(pa.large_string())
    except pa.ArrowInvalid as err:
        raise PayloadError(f"a string that is not UTF-8 ({err})") from err


@functools.lru_cache(maxsize=256)
def fixed_dtype(layout: CdrLayout, base: int = 0, width: int = 0) -> np.dtype[np.void]:
    """The fixed fields of a layout as a structured dtype (little endian), in rows of
    ``width`` bytes (default: just the fixed fields) that hold them from ``base`` on."""
    return np.dtype(
        {
            "names": [f.name for f in layout.fixed],
            "formats": ["<" + PRIMITIVES[f.kind][0] for f in layout.fixed],
            "offsets": [base + f.offset for f in layout.fixed],
            "itemsize": max(width, base + layout.fixed_size),
        }
    )


#: A variable field of a block: its bytes concatenated, and each message's length.
Spans = tuple[np.ndarray, np.ndarray]


class _Block:
    """One block's payloads, checked as the walk over their fields goes."""

    def __init__(self, layout: CdrLayout, block: MessageBlock) -> None:
        self.layout = layout
        self.data = np.frombuffer(block.buf, dtype=np.uint8)
        self.start = block.start.astype(np.int64, copy=False)
        self.end = block.end.astype(np.int64, copy=False)
        self.rows = len(self.start)

    def fail(self, rows: np.ndarray, problem: str) -> PayloadError:
        first = int(np.flatnonzero(rows)[0])
        return PayloadError(f"{self.layout.name} message {first} of its chunk: {problem}")

    def decode(self) -> tuple[dict[str, np.ndarray], dict[str, Spans]]:
        """The fixed fields' values and the variable fields' spans."""
        size = self.end - self.start
        short = size < _HEADER + self.layout.fixed_size
        if np.any(short):
            raise self.fail(short, "shorter than its fixed fields")
        if bool(np.all(size == size[0])):
            uniform = self._uniform(_gather(self.data, self.start, int(size[0])))
            if uniform is not None:
                return uniform
        head = _gather(self.data, self.start, _HEADER)
        self._check_header(head)
        fixed = _gather(self.data, self.start + _HEADER, self.layout.fixed_size)
        return self._fixed(fixed, 0), self._variable()

    def _check_header(self, head: np.ndarray) -> None:
        wrong = (head[:, 0] != 0) | (head[:, 1] != ENCAPSULATION[1])
        if np.any(wrong):
            raise self.fail(wrong, "not plain little-endian CDR (encapsulation 00 01)")

    def _fixed(self, rows: np.ndarray, base: int) -> dict[str, np.ndarray]:
        """The fixed fields of gathered rows (contiguous), which hold them from ``base`` on."""
        dtype = fixed_dtype(self.layout, base, rows.shape[1])
        values = rows.view(dtype).reshape(self.rows)
        return {f.name: values[f.name] for f in self.layout.fixed}

    def _uniform(self, rows: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, Spans]] | None:
        """Payloads of one length (one gather): their variable fields sit where the first
        message has them if every message has the first one's lengths (checked with one
        structured view of the rows); None if not."""
        self._check_header(rows[:, :_HEADER])
        width = rows.shape[1]
        first = rows[0].tobytes()
        at = _HEADER + self.layout.fixed_size
        places: list[tuple[str, int, int]] = []  # field, value offset, length
        checks: dict[str, tuple[str, int]] = {}  # what must equal the first message's bytes
        for index, item in enumerate(self.layout.variable):
            at += (-(at - _HEADER)) % 4
            if at + 4 > width:
                return None
            checks[f"count{index}"] = ("<u4", at)
            count = int.from_bytes(first[at : at + 4], "little")
            value, at = at + 4, at + 4 + count
            if at > width or (item.kind == STRING and (count < 1 or first[at - 1] != 0)):
                return None
            if item.kind == STRING:
                checks[f"nul{index}"] = ("u1", at - 1)
                count -= 1
            places.append((item.name, value, count))
        if checks:
            view = rows.view(
                np.dtype(
                    {
                        "names": list(checks),
                        "formats": [kind for kind, _ in checks.values()],
                        "offsets": [offset for _, offset in checks.values()],
                        "itemsize": width,
                    }
                )
            ).reshape(self.rows)
            if not all(bool(np.all(view[name] == view[name][0])) for name in checks):
                return None
        spans = {
            name: (
                np.ascontiguousarray(rows[:, value : value + count]).reshape(-1),
                np.full(self.rows, count, dtype=np.int64),
            )
            for name, value, count in places
        }
        return self._fixed(rows, _HEADER), spans

    def _variable(self) -> dict[str, Spans]:
        out: dict[str, Spans] = {}
        body = self.start + _HEADER
        at = body + self.layout.fixed_size
        for item in self.layout.variable:
            at = at + (-(at - body)) % 4
            outside = at + 4 > self.end
            if np.any(outside):
                raise self.fail(outside, f"cut before the length of {item.name}")
            count = _gather(self.data, at, 4).copy().view("<u4").reshape(self.rows)
            count = count.astype(np.int64)
            value = at + 4
            at = value + count
            outside = at > self.end
            if np.any(outside):
                raise self.fail(outside, f"{item.name} runs past the end of the message")
            if item.kind == STRING:
                unterminated = (count < 1) | (self.data[np.maximum(at - 1, 0)] != 0)
                if np.any(unterminated):
                    raise self.fail(unterminated, f"string {item.name} without its NUL")
                count = count - 1
            out[item.name] = (_spans(self.data, value, count), count)
        return out


def cdr_table(
    blocks: Sequence[MessageBlock], layout: CdrLayout, order: Sequence[str] = ()
) -> pa.Table:
    """The CDR payloads of one channel as an Arrow table, one row per message, file order.

    Columns follow ``order`` (the JSON schema's properties) where they are in it, then the
    layout's own order; integers are int64, floats float64, byte sequences ``<name>_hex``.
    """
    fixed: dict[str, list[np.ndarray]] = {f.name: [] for f in layout.fixed}
    spans: dict[str, list[Spans]] = {f.name: [] for f in layout.variable}
    for block in blocks:
        if len(block.start):
            values, located = _Block(layout, block).decode()
            for name, value in values.items():
                fixed[name].append(value)
            for name, span in located.items():
                spans[name].append(span)
    columns: dict[str, pa.Array] = {}
    for item in layout.fields:
        if item.variable:
            found = spans[item.name]
            flat = np.concatenate([f[0] for f in found]) if found else np.zeros(0, np.uint8)
            lengths = np.concatenate([f[1] for f in found]) if found else np.zeros(0, np.int64)
            columns[item.column] = _text_array(flat, lengths, item.kind == BYTES)
        else:
            kind = _ARROW[item.kind]
            dtype = kind.to_pandas_dtype()
            parts = fixed[item.name]
            column = np.concatenate(parts, dtype=dtype) if parts else np.zeros(0, dtype)
            columns[item.column] = from_numpy(column)
    ranked = {name: rank for rank, name in enumerate(order)}
    names = sorted(columns, key=lambda name: ranked.get(name, len(ranked)))
    return pa.table({name: columns[name] for name in names})

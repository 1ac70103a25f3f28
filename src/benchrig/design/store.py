"""The sweep's output: a Parquet dataset directory, one file per batch, each written atomically.

``OUT/part-<first id>-<last id>.parquet`` holds a batch's rows; ``OUT/_sweep.json`` the settings
and design space. A part is written to a dot-file and renamed into place, so readers (pandas,
pyarrow, duckdb, which skip ``_`` and ``.`` files) never see half a file and a killed sweep loses
at most the batches in flight. ``--resume`` reads the ``design_id`` column of the parts present.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from benchrig.errors import InputError

META_NAME = "_sweep.json"
FORMAT_VERSION = 1


def part_name(ids: NDArray[np.int64]) -> str:
    """File name of the part holding these design ids."""
    return f"part-{int(ids[0]):09d}-{int(ids[-1]):09d}.parquet"


def write_part(out: Path, columns: dict[str, NDArray[np.generic]]) -> Path:
    """Write one batch's rows atomically; returns the part's path."""
    table = pa.table({name: pa.array(values) for name, values in columns.items()})
    path = out / part_name(columns["design_id"].astype(np.int64))
    tmp = out / f".{path.name}.{os.getpid()}.tmp"
    pq.write_table(table, tmp, compression="zstd")
    os.replace(tmp, path)
    return path


def _write_json(path: Path, payload: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(payload, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


def open_output(out: Path, meta: dict[str, Any], resume: bool) -> set[int]:
    """Prepare ``out`` for a sweep described by ``meta``; the ids already done (with ``resume``).

    Refuses an existing non-empty output without ``resume`` (nothing is overwritten), and a
    resume whose settings or space differ from those the output was written with.
    """
    payload = {"format": FORMAT_VERSION, **meta}
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a directory (a sweep writes a Parquet dataset)")
    parts = sorted(out.glob("part-*.parquet")) if out.is_dir() else []
    meta_path = out / META_NAME
    if not resume:
        if parts:  # metadata alone (a sweep that never got a result) is simply replaced
            raise InputError(
                f"{out}: already holds a sweep; pass --resume to continue it, or choose "
                "another --out"
            )
        out.mkdir(parents=True, exist_ok=True)
        _write_json(meta_path, payload)
        return set()
    if not meta_path.exists():
        if parts:
            raise InputError(f"{out}: has parts but no {META_NAME}; cannot tell what it holds")
        out.mkdir(parents=True, exist_ok=True)
        _write_json(meta_path, payload)
        return set()
    try:
        previous = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise InputError(f"{meta_path}: unreadable ({err})") from err
    for key in sorted(set(payload) | set(previous)):
        if previous.get(key) != payload.get(key):
            raise InputError(
                f"{meta_path}: field {key!r} is {previous.get(key)!r} in the output but "
                f"{payload.get(key)!r} now; resume with the same options or choose another --out"
            )
    return done_ids(out)


def done_ids(out: Path) -> set[int]:
    """Design ids present in the parts of ``out``."""
    done: set[int] = set()
    for part in sorted(out.glob("part-*.parquet")):
        column = pq.read_table(part, columns=["design_id"]).column("design_id")
        done.update(int(v) for v in column.to_numpy())
    return done


def read_results(out: Path | str) -> Any:
    """The whole dataset as a pandas DataFrame sorted by design id."""
    import pandas as pd

    out = Path(out)
    parts = sorted(out.glob("part-*.parquet"))
    if not parts:
        raise InputError(f"{out}: no results (no part-*.parquet files)")
    frame = pd.concat([pq.read_table(p).to_pandas() for p in parts], ignore_index=True)
    return frame.sort_values("design_id", kind="stable").reset_index(drop=True)


def read_meta(out: Path) -> dict[str, Any]:
    """The sweep's metadata, or an empty dict if there is none."""
    path = out / META_NAME
    if not path.exists():
        return {}
    result: dict[str, Any] = json.loads(path.read_text())
    return result

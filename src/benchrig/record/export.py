"""Export a log as one table per channel (Parquet or CSV), its attachments and a manifest.

Raw CAN channels get decoded columns (``decoded.<field>``) when a decoder is passed: a callable
``decode_can(frame: CanFrame) -> mapping or None`` (None: a frame it does not know). It must be
a function of the frame's id, flags and data: results are cached on them. ``benchrig.record``
imports no device code; the CLI passes the AK60 decoder of ``benchrig.devices``.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path
from typing import Any, Literal

import pandas as pd

from benchrig.errors import LogError
from benchrig.files import replacing, write_atomic
from benchrig.record import schemas
from benchrig.record.reader import BenchLog, open_log


@dataclass(frozen=True)
class CanFrame:
    """One row of a ``/can/tx`` or ``/can/rx`` table, as a decoder sees it."""

    arbitration_id: int
    is_extended_id: bool
    dlc: int
    data: bytes
    is_error_frame: bool
    is_remote_frame: bool
    timestamp: float
    direction: str
    bus: str


CanDecoder = Callable[[CanFrame], Mapping[str, Any] | None]
ExportFormat = Literal["parquet", "csv"]
MANIFEST = "manifest.json"
#: The first column of every table: receipt time, UTC (``log_time_ns`` holds the same in ns).
LOG_TIME = "log_time"
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


def table_stem(topic: str) -> str:
    """The file name of a topic's table, without suffix: ``/motor/A/state`` -> ``motor.A.state``."""
    stem = ".".join(part for part in topic.split("/") if part)
    return _UNSAFE.sub("_", stem) or "root"


def _as_mapping(decoded: Any) -> Mapping[str, Any] | None:
    if decoded is None:
        return None
    if isinstance(decoded, Mapping):
        return decoded
    if is_dataclass(decoded) and not isinstance(decoded, type):
        return asdict(decoded)
    if hasattr(decoded, "_asdict"):
        return dict(decoded._asdict())
    return {"value": decoded}


def _column(frame: pd.DataFrame, name: str, default: Any) -> list[Any]:
    if name in frame:
        return [default if pd.isna(v) else v for v in frame[name].tolist()]
    return [default] * len(frame)


def decode_frames(frame: pd.DataFrame, direction: str, decode_can: CanDecoder) -> pd.DataFrame:
    """``frame`` (a ``/can/tx`` or ``/can/rx`` table) with ``decoded.<field>`` columns added.

    A decoder that raises on a frame does not stop the export: ``decoded.decode_error`` says why.
    """
    rows: list[Mapping[str, Any]] = []
    cache: dict[tuple[Any, ...], Mapping[str, Any]] = {}
    columns = zip(
        _column(frame, "arbitration_id", 0),
        _column(frame, "is_extended_id", False),
        _column(frame, "dlc", 0),
        _column(frame, "data_hex", ""),
        _column(frame, "is_error_frame", False),
        _column(frame, "is_remote_frame", False),
        _column(frame, "timestamp", 0.0),
        _column(frame, "bus", ""),
        strict=True,
    )
    for arbitration_id, extended, dlc, data_hex, error, remote, stamp, bus in columns:
        key = (arbitration_id, extended, dlc, data_hex, error, remote, bus)
        decoded = cache.get(key)
        if decoded is None:
            try:
                can_frame = CanFrame(
                    int(arbitration_id),
                    bool(extended),
                    int(dlc),
                    bytes.fromhex(data_hex),
                    bool(error),
                    bool(remote),
                    float(stamp),
                    direction,
                    str(bus),
                )
                decoded = _as_mapping(decode_can(can_frame)) or {}
            except Exception as err:  # a decoder's failure on one frame is data, not a crash
                decoded = {"decode_error": f"{type(err).__name__}: {err}"}
            cache[key] = decoded
        rows.append(decoded)
    decoded_frame = pd.DataFrame.from_records(rows, index=frame.index)
    if decoded_frame.empty and not len(decoded_frame.columns):
        return frame
    decoded_frame.columns = [f"decoded.{name}" for name in decoded_frame.columns]
    return pd.concat([frame, decoded_frame], axis=1)


def _write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    with replacing(path) as temp:
        write(temp)


def _as_text_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """Object columns as text: Parquet needs one type a column (a decoder may mix them)."""
    mixed = [c for c in frame.columns if frame[c].dtype == object]
    return frame.assign(**{c: frame[c].map(lambda v: None if v is None else str(v)) for c in mixed})


def _write_table(frame: pd.DataFrame, path: Path, to: ExportFormat) -> None:
    """One table; ``log_time`` is a plain first column (pandas, pyarrow and duckdb agree)."""
    frame = frame.rename_axis(LOG_TIME).reset_index()
    if to == "parquet":
        import pyarrow as pa

        try:
            _write_atomically(path, lambda p: frame.to_parquet(p, engine="pyarrow", index=False))
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            text = _as_text_columns(frame)
            _write_atomically(path, lambda p: text.to_parquet(p, engine="pyarrow", index=False))
    else:
        _write_atomically(
            path, lambda p: frame.to_csv(p, index=False, date_format="%Y-%m-%dT%H:%M:%S.%fZ")
        )


def _check_out_dir(folder: Path, overwrite: bool) -> None:
    """An existing folder with files in it is kept unless ``overwrite`` (``--force``)."""
    if folder.exists() and not folder.is_dir():
        raise LogError(f"{folder}: exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not overwrite:
        raise LogError(
            f"{folder}: exists and holds files; choose another folder, or overwrite with --force"
        )


def export(
    log: BenchLog | str | os.PathLike[str],
    to: ExportFormat,
    out_dir: str | os.PathLike[str],
    decode_can: CanDecoder | None = None,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Write every channel of ``log`` to ``out_dir`` as ``<stem>.parquet`` or ``<stem>.csv``.

    Also writes the attachments under ``attachments/`` and ``manifest.json`` (topic, file, rows,
    columns of each table, ``log_time`` first, the metadata and the log's integrity). Returns the
    manifest. A folder that already holds files is refused unless ``overwrite``.
    """
    if to not in ("parquet", "csv"):
        raise LogError(f"export format must be parquet or csv, got {to!r}")
    folder = Path(out_dir)
    _check_out_dir(folder, overwrite)
    opened = log if isinstance(log, BenchLog) else open_log(log)
    folder.mkdir(parents=True, exist_ok=True)
    tables: list[dict[str, Any]] = []
    notes: list[str] = []
    stems: set[str] = set()
    for topic in opened.topics:
        frame = opened.table(topic, cache=False)  # one table in memory at a time
        decoded = False
        if topic in (schemas.CAN_TX, schemas.CAN_RX) and len(frame):
            if decode_can is not None:
                frame = decode_frames(frame, topic.rsplit("/", 1)[-1], decode_can)
                decoded = True
            elif not any("decoder" in note for note in notes):
                notes.append("CAN frames exported raw: no frame decoder was given")
        stem = table_stem(topic)
        while stem in stems:
            stem += "_"
        stems.add(stem)
        path = folder / f"{stem}.{to}"
        _write_table(frame, path, to)
        tables.append(
            {
                "topic": topic,
                "file": path.name,
                "rows": len(frame),
                "columns": [LOG_TIME, *(str(c) for c in frame.columns)],
                "can_decoded": decoded,
            }
        )
    attachments: list[dict[str, Any]] = []
    used: set[str] = set()
    if opened.attachments:
        (folder / "attachments").mkdir(exist_ok=True)
    for name, attachment in opened.attachments.items():
        safe = _UNSAFE.sub("_", Path(name).name) or "attachment"
        while safe in used:
            safe = f"_{safe}"
        used.add(safe)
        write_atomic(folder / "attachments" / safe, attachment.data)
        attachments.append(
            {"name": name, "file": f"attachments/{safe}", "media_type": attachment.media_type}
        )
    manifest = {
        "schema_version": 1,
        "log": str(opened.path),
        "format": to,
        "tables": tables,
        "attachments": attachments,
        "metadata": opened.metadata,
        "integrity": opened.integrity.to_dict(),
        "notes": notes,
    }
    text = json.dumps(manifest, indent=2, allow_nan=False) + "\n"
    write_atomic(folder / MANIFEST, text.encode("utf-8"))
    return manifest

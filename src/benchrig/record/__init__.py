"""Every run recorded to one self-describing MCAP file, and read back as tables.

Write: ``Recorder(path)`` then ``start(metadata, attachments)``, ``write(topic, message)``,
``write_can(frame, "tx"|"rx", bus)`` and ``close(outcome, reason)``. Read: ``open_log(path)``
(typed DataFrames per topic, metadata, attachments, integrity), ``describe(log)`` (the run
story), ``export(log, "parquet"|"csv", folder)`` and ``recover(path, out)`` for cut logs.
Topics and their JSON schemas are in ``benchrig.record.schemas``. The recorder (and with it the
mcap writer) is imported on first use, so a reader such as ``benchrig report`` does not pay for
it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from benchrig.record import schemas
from benchrig.record.describe import describe
from benchrig.record.export import CanDecoder, CanFrame, export, table_stem
from benchrig.record.reader import Attachment, BenchLog, ChannelInfo, Integrity, open_log
from benchrig.record.recover import RecoveryReport, recover

if TYPE_CHECKING:
    from benchrig.record.recorder import CanMessage, Recorder, RecorderStats

_LAZY = {"CanMessage": "recorder", "Recorder": "recorder", "RecorderStats": "recorder"}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


__all__ = [
    "Attachment",
    "BenchLog",
    "CanDecoder",
    "CanFrame",
    "CanMessage",
    "ChannelInfo",
    "Integrity",
    "Recorder",
    "RecorderStats",
    "RecoveryReport",
    "describe",
    "export",
    "open_log",
    "recover",
    "schemas",
    "table_stem",
]

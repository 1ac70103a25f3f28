"""Every run recorded to one self-describing MCAP file, and read back as tables.

Write: ``Recorder(path)`` then ``start(metadata, attachments)``, ``write(topic, message)``,
``write_can(frame, "tx"|"rx", bus)`` and ``close(outcome, reason)``. Read: ``open_log(path)``
(typed DataFrames per topic, metadata, attachments, integrity), ``describe(log)`` (the run
story), ``export(log, "parquet"|"csv", folder)`` and ``recover(path, out)`` for cut logs.
Topics and their JSON schemas are in ``benchrig.record.schemas`` (the high-rate topics are
written as CDR with ros2msg schemas, read into the same columns: ``docs/log-format.md``). Each
name is imported on first use: a run's recorder does not pay for pandas (the readers), a reader
such as ``benchrig report`` does not pay for the mcap writer.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from benchrig.record import schemas

if TYPE_CHECKING:
    from benchrig.record.describe import describe
    from benchrig.record.export import CanDecoder, CanFrame, export, table_stem
    from benchrig.record.reader import Attachment, BenchLog, ChannelInfo, Integrity, open_log
    from benchrig.record.recorder import CanMessage, Recorder, RecorderStats
    from benchrig.record.recover import RecoveryReport, recover

_LAZY = {
    "Attachment": "reader",
    "BenchLog": "reader",
    "CanDecoder": "export",
    "CanFrame": "export",
    "CanMessage": "recorder",
    "ChannelInfo": "reader",
    "Integrity": "reader",
    "Recorder": "recorder",
    "RecorderStats": "recorder",
    "RecoveryReport": "recover",
    "describe": "describe",
    "export": "export",
    "open_log": "reader",
    "recover": "recover",
    "table_stem": "export",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


class _Package(types.ModuleType):
    """``describe``, ``export`` and ``recover`` name both a submodule and its function: importing
    the submodule must not make the package's name point at the module instead."""

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and _LAZY.get(name) == name:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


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

"""Fixtures of the viz tests, and their helper module ``vizkit``.

The suite runs with ``--import-mode=importlib``: ``vizkit.py`` beside this file is loaded here
by path and registered as ``vizkit`` before the test modules import from it.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from benchrig.record import BenchLog, open_log
from benchrig.viz import RebuildResult, RrdContents, read_rrd, rebuild_from_log


def _load_kit() -> object:
    if "vizkit" in sys.modules:
        return sys.modules["vizkit"]
    spec = importlib.util.spec_from_file_location("vizkit", Path(__file__).with_name("vizkit.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["vizkit"] = module
    spec.loader.exec_module(module)
    return module


vizkit = _load_kit()
PASS_LOG: Path = vizkit.PASS_LOG  # type: ignore[attr-defined]


@dataclass(frozen=True)
class Rebuilt:
    """A log, its views rebuilt into an .rrd, and that file read back."""

    log: BenchLog
    path: Path
    result: RebuildResult
    rrd: RrdContents


@pytest.fixture(scope="session")
def pass_log() -> BenchLog:
    return open_log(PASS_LOG)


@pytest.fixture(scope="session")
def rebuilt(pass_log: BenchLog, tmp_path_factory: pytest.TempPathFactory) -> Rebuilt:
    path = tmp_path_factory.mktemp("rebuilt") / "views.rrd"
    result = rebuild_from_log(pass_log, save=path)
    return Rebuilt(pass_log, path, result, read_rrd(path))

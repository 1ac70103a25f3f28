"""Fixtures of the record tests, and their helper modules ``recordkit`` and ``thirdparty``.

The suite runs with ``--import-mode=importlib`` (test folders are not on ``sys.path``), so the
helpers beside this file are loaded here by path and registered as ``recordkit``; conftest files
load before the test modules, which then ``from recordkit import ...``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest


def _load_kit(name: str) -> object:
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


recordkit = _load_kit("recordkit")
_load_kit("thirdparty")


@pytest.fixture(scope="module")
def run_log(tmp_path_factory: pytest.TempPathFactory):  # -> recordkit.Truth
    """One synthetic run log shared by the read-only tests of a module."""
    return recordkit.write_run(tmp_path_factory.mktemp("run") / "run.mcap")  # type: ignore[attr-defined]

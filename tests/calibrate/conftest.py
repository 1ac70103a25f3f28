"""Fixtures of the calibration tests: a faulted twin's calibration run and pull run, shared by
the module (each twin run costs seconds)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the helpers calib_synth.py and calib_twin.py

from calib_twin import FAULTS, TwinLogs, quick_rig  # noqa: E402


@pytest.fixture(scope="module")
def twin_logs(tmp_path_factory: pytest.TempPathFactory, twin_runs: Any) -> TwinLogs:
    """calibrate_quick.yaml and pull_en.yaml on the faulted twin (once per module)."""
    rig = quick_rig(tmp_path_factory.mktemp("calibrate-rig"))
    calibration = twin_runs("calibrate_quick.yaml", FAULTS, rig)
    pull = twin_runs("pull_en.yaml", FAULTS, rig)
    return TwinLogs(calibration.result.log_path, pull.result.log_path, rig)

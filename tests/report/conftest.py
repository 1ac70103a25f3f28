"""Fixtures of the report tests: the fixture logs and synthetic runs with known numbers."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the helpers report_synth.py and report_cdp.py

LOGS = HERE.parents[1] / "fixtures" / "logs"
PASS_LOG = LOGS / "quick_pull_pass.mcap"
WEAK_LOG = LOGS / "quick_pull_weak_motor.mcap"
SILENT_LOG = LOGS / "quick_pull_motor_silent.mcap"
TRUNCATED_LOG = LOGS / "quick_pull_truncated.mcap"


@pytest.fixture(scope="session")
def fixture_logs() -> dict[str, Path]:
    """The fixture logs by short name (skip if they were not generated)."""
    logs = {"pass": PASS_LOG, "weak": WEAK_LOG, "silent": SILENT_LOG, "truncated": TRUNCATED_LOG}
    missing = [str(p) for p in logs.values() if not p.exists()]
    if missing:
        pytest.skip(f"fixture logs missing ({missing}): run fixtures/make_fixtures.py")
    return logs

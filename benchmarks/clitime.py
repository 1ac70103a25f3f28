"""Timing whole ``benchrig`` commands as a user runs them (shared by the benchmarks)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path


def benchrig_command() -> list[str]:
    """The ``benchrig`` console script beside this interpreter (``python -m benchrig`` else)."""
    script = Path(sys.executable).with_name("benchrig")
    return [str(script)] if script.exists() else [sys.executable, "-m", "benchrig"]


def command_s(*args: str, check: bool = True) -> float:
    """Wall time of one whole ``benchrig`` command, bytecode cached as on an installed copy
    (this sandbox sets PYTHONDONTWRITEBYTECODE, which a user's shell does not)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    started = time.perf_counter()
    done = subprocess.run([*benchrig_command(), *args], capture_output=True, env=env, check=False)
    elapsed = time.perf_counter() - started
    if check and done.returncode != 0:
        raise RuntimeError(
            f"benchrig {' '.join(args)} exited {done.returncode}: {done.stderr.decode()[-400:]}"
        )
    return elapsed

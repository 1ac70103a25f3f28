"""Timing whole ``benchrig`` commands as a user runs them (shared by the benchmarks)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def benchrig_command() -> list[str]:
    """The ``benchrig`` console script beside this interpreter (``python -m benchrig`` else)."""
    script = Path(sys.executable).with_name("benchrig")
    return [str(script)] if script.exists() else [sys.executable, "-m", "benchrig"]


@contextmanager
def one_core(pinned: bool = True) -> Iterator[None]:
    """Inside, this process (and so each command started) runs on one core only: a command's
    serial path, where ``benchrig.forked`` finds no other core and does all the work itself."""
    cores = os.sched_getaffinity(0)
    if pinned:
        os.sched_setaffinity(0, {min(cores)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, cores)


def command_s(*args: str, check: bool = True, on_one_core: bool = False) -> float:
    """Wall time of one whole ``benchrig`` command, bytecode cached as on an installed copy
    (this sandbox sets PYTHONDONTWRITEBYTECODE, which a user's shell does not);
    ``on_one_core``: pinned to one core."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with one_core(on_one_core):
        started = time.perf_counter()
        done = subprocess.run(
            [*benchrig_command(), *args], capture_output=True, env=env, check=False
        )
    elapsed = time.perf_counter() - started
    if check and done.returncode != 0:
        raise RuntimeError(
            f"benchrig {' '.join(args)} exited {done.returncode}: {done.stderr.decode()[-400:]}"
        )
    return elapsed

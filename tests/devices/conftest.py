"""Fixtures of the device tests: a guard that fails any test leaking a thread or a pty."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Iterator

import pytest


def _pty_fds() -> set[str]:
    found = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith(("/dev/pts/", "/dev/ptmx")):
            found.add(f"{fd}->{target}")
    return found


@pytest.fixture(autouse=True)
def no_leaks() -> Iterator[None]:
    """Every thread and pty a test opens must be gone when it ends."""
    threads_before = set(threading.enumerate())
    ptys_before = _pty_fds()
    yield
    deadline = time.monotonic() + 2.0
    while True:
        extra = [t for t in threading.enumerate() if t not in threads_before and t.is_alive()]
        if not extra or time.monotonic() > deadline:
            break
        time.sleep(0.01)
    assert not extra, f"leaked threads: {[t.name for t in extra]}"
    leaked = _pty_fds() - ptys_before
    assert not leaked, f"leaked pty fds: {sorted(leaked)}"

"""Shared test fixtures: the in-process CLI runner and a guard against leaked threads."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import pytest

from benchrig.cli import main

#: Threads that libraries keep for the life of the process (not ours to join).
_PERSISTENT_THREAD_PREFIXES = ("rerun", "pydevd", "asyncio_")


@dataclass
class CliResult:
    """Exit code and captured output of one in-process `benchrig` invocation."""

    exit_code: int
    stdout: str
    stderr: str


@pytest.fixture
def run_cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    """Run `benchrig ARGS...` in this process and return its exit code and output."""

    def invoke(*args: str) -> CliResult:
        capsys.readouterr()
        try:
            main(list(args))
            code = 0
        except SystemExit as done:
            code = done.code if isinstance(done.code, int) else (0 if done.code is None else 1)
        out, err = capsys.readouterr()
        return CliResult(code, out, err)

    return invoke


def _ours(thread: threading.Thread) -> bool:
    return thread.is_alive() and not thread.name.startswith(_PERSISTENT_THREAD_PREFIXES)


@pytest.fixture(autouse=True)
def no_leaked_threads() -> Iterator[None]:
    """Fail a test that leaves a thread of its own running (a bus, a port, a recorder)."""
    before = set(threading.enumerate())
    yield
    deadline = time.monotonic() + 2.0
    while True:
        leaked = [t for t in threading.enumerate() if t not in before and _ours(t)]
        if not leaked or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    assert not leaked, f"threads left running: {[t.name for t in leaked]}"

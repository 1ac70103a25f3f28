"""``benchrig.forked.core_free``: the gate of the figure pool and the stance searches ahead."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from benchrig.forked import core_free, cores, runnable_others

_SPIN = "import sys\nprint('spinning', flush=True)\nwhile True:\n    pass\n"


@contextmanager
def _spinners(count: int) -> Iterator[None]:
    """``count`` processes that keep a core each busy (runnable all the time) while inside."""
    spinners = [
        subprocess.Popen([sys.executable, "-c", _SPIN], stdout=subprocess.PIPE, text=True)
        for _ in range(count)
    ]
    try:
        for spinner in spinners:
            assert spinner.stdout is not None and spinner.stdout.readline() == "spinning\n"
        yield
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait()
            if spinner.stdout is not None:
                spinner.stdout.close()


@pytest.mark.skipif(not Path("/proc/loadavg").exists(), reason="no /proc/loadavg here")
def test_every_core_taken_by_other_processes_leaves_none_free() -> None:
    with _spinners(cores()):
        others = runnable_others()
        assert others is not None and others >= cores()
        assert not core_free()


@pytest.mark.skipif(not Path("/proc/loadavg").exists(), reason="no /proc/loadavg here")
def test_another_process_running_is_counted() -> None:
    with _spinners(1):
        others = runnable_others(looks=5)
        assert others is not None and others >= 1

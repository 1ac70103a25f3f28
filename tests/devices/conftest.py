"""Fixtures of the device tests: a simulated bench per MIT variant and a bus on its channel,
and the helper module ``twinkit`` (loaded by path: the suite runs with importlib mode)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from benchrig.devices import CanDispatcher
from benchrig.sim import SimulatedBench


def _load_kit() -> object:
    if "twinkit" in sys.modules:
        return sys.modules["twinkit"]
    spec = importlib.util.spec_from_file_location("twinkit", Path(__file__).with_name("twinkit.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["twinkit"] = module
    spec.loader.exec_module(module)
    return module


twinkit = _load_kit()


@pytest.fixture(autouse=True)
def _close_leftover_dispatchers():
    """A failing test may leave motors open: stop their Notifiers so the leak guard stays quiet
    about the consequence and reports the cause."""
    yield
    for dispatcher in list(CanDispatcher._registry.values()):
        dispatcher.close()
    CanDispatcher._registry.clear()


@pytest.fixture(params=twinkit.PROTOCOLS)  # type: ignore[attr-defined]
def protocol(request):
    return request.param


@pytest.fixture
def bench(protocol):
    with SimulatedBench(protocol=protocol, instant=True) as b:
        yield b


@pytest.fixture
def bus(bench):
    bus = bench.open_bus()
    yield bus
    bus.shutdown()

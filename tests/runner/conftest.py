"""Fixtures of the runner's tests: two motor drivers on the instant twins' bus."""

from __future__ import annotations

import pytest

from benchrig.devices import Ak60Motor
from benchrig.sim import SimulatedBench


@pytest.fixture
def twin_pair():
    """The instant twins and two enabled drivers, A (CAN ID 1) and D (2), on one bus."""
    with SimulatedBench(instant=True) as bench:
        bus = bench.open_bus()
        pair = {"A": Ak60Motor(bus, 1, name="A"), "D": Ak60Motor(bus, 2, name="D")}
        try:
            for motor in pair.values():
                motor.enable()
            yield bench, pair
        finally:
            for motor in pair.values():
                motor.close()
            bus.shutdown()

"""The floor under a biped's feet: one carriage, cable and load pushed by every foot in contact,
so a foot alone drags the whole load and two feet share it."""

from __future__ import annotations

import numpy as np
import pytest

from benchrig.sim.ground import STANDARD_GRAVITY_M_S2, GroundParams, Load, SharedFloor

DT = 2.5e-4
V = -0.05  # the stance's velocity: the carriage is pushed towards -x (scale sign -1)
LOAD = Load(mass_kg=2.268, static_friction=1.2, kinetic_friction=1.1)


def _walk(
    floor: SharedFloor, touching: list[bool], seconds: float, speeds: tuple[float, ...] = (V, V)
) -> list[float]:
    """Every foot in ``touching`` pressed 2 mm into the floor moving at its speed (default V),
    the others 5 cm above it; the cable's tension at each step."""
    tension = []
    x = [0.0 for _ in floor.feet]
    for _ in range(round(seconds / DT)):
        for i, (foot, down) in enumerate(zip(floor.feet, touching, strict=True)):
            x[i] += speeds[i] * DT
            foot.step(DT, (x[i], -0.002 if down else 0.05), (speeds[i], 0.0))
        floor.step(DT)
        tension.append(floor.rail.tension_n)
    return tension


def test_a_foot_alone_drags_the_whole_load_and_two_share_it() -> None:
    floor = SharedFloor(GroundParams(), LOAD, drag_sign=-1)
    left, right = floor.foot(0.0), floor.foot(0.0)
    tension = _walk(floor, [True, False], 2.0)
    sliding = LOAD.kinetic_friction * LOAD.mass_kg * STANDARD_GRAVITY_M_S2  # 24.5 N
    assert np.mean(tension[-2000:]) == pytest.approx(sliding, rel=0.05)
    assert right.tangential_n == 0.0 and right.normal_n == 0.0
    assert abs(left.tangential_n) == pytest.approx(sliding, rel=0.1)  # the one foot pushes it all
    # Both feet down, moving with the floor: together they push what one pushed.
    tension = _walk(floor, [True, True], 1.0)
    assert np.mean(tension[-2000:]) == pytest.approx(sliding, rel=0.05)
    total = abs(left.tangential_n + right.tangential_n)
    assert total == pytest.approx(sliding, rel=0.1)
    # Touching down at the floor's speed, the new foot does not scuff it.
    assert right.slips == 0
    # Every foot sees the one carriage.
    assert left.carriage_x == right.carriage_x == floor.rail.carriage_x < 0.0


def test_a_foot_touching_down_at_rest_scuffs_the_moving_floor() -> None:
    floor = SharedFloor(GroundParams(), LOAD, drag_sign=-1)
    left, right = floor.foot(0.0), floor.foot(0.0)
    _walk(floor, [True, False], 1.5)
    _walk(floor, [True, True], 0.3, speeds=(V, 0.0))  # the swing ended with the foot at rest
    assert left.slips + right.slips >= 1  # one of them gives: the two feet fight on one floor

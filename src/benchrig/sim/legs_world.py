"""The worlds of a rig with several legs, as the devices they share see them.

A biped on its boom arm: each leg is a ``SimWorld`` of its own (its joints, its links, its foot's
contact); the boom carries the body, so there is no balance to simulate. The legs' worlds are
integrated together in lockstep under one lock, and walk on one floor (``SharedFloor``): one
carriage moving under the body, one cable through the crane scale to the one load, pushed by
every foot in contact, so a foot alone in its stance drags the whole load. What else the legs
share is seen through this: the ESP32 sets ``<leg>.<link>`` axes, the operator clamps, releases,
moves links and lowers the body onto the floor.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping

from benchrig.errors import RigError
from benchrig.model.legs import split_name
from benchrig.sim.frame_clock import FrameClock
from benchrig.sim.ground import GroundParams, Load, SharedFloor
from benchrig.sim.world import GROUND_MAX_SUBSTEPS, SimWorld


class LegWorlds:
    """Every leg's world behind the shared devices (scale, ESP32, operator)."""

    def __init__(self, worlds: Mapping[str, SimWorld]) -> None:
        if not worlds:
            raise RigError("a rig with legs needs at least one leg")
        self.worlds = dict(worlds)
        self.first = next(iter(self.worlds.values()))
        self.floor: SharedFloor | None = None
        self._lock = threading.RLock()
        self._clock = self.first._clock
        self._t = self._clock()
        self._frames = FrameClock()
        for world in self.worlds.values():
            world.join(self._lock, self.advance)

    def advance(self, frame_s: float | None = None) -> None:
        """Integrate every leg in the same whole steps, the floor after each, up to now or up
        to a motor's frame of time ``frame_s`` (``benchrig.sim.frame_clock``). Whole steps: the
        four motors' commands and replies of one control cycle come within a millisecond, and
        a step for each of them would cost the twins' thread more than the host gives it."""
        with self._lock:
            target = self._frames.target(self._clock(), frame_s)
            gap = target - self._t
            step_s = min(w.step_s() for w in self.worlds.values())
            if gap < step_s:
                return
            most = GROUND_MAX_SUBSTEPS if self.floor else self.first.params.max_substeps
            steps = math.floor(gap / step_s)
            dt = step_s
            if steps > most:  # a long stall: fewer, longer steps
                steps, dt = most, gap / most
            for _ in range(steps):
                for world in self.worlds.values():
                    world._step(dt)
                if self.floor is not None:
                    self.floor.step(dt)
            self._t += steps * dt

    def world_of(self, name: str) -> tuple[SimWorld, str]:
        """``left.A`` -> the left leg's world and ``A`` (``RigError`` for an unknown leg)."""
        leg, local = split_name(name)
        world = self.worlds.get(leg)
        if world is None:
            raise RigError(f"no leg {leg!r} in {name!r}; legs: {', '.join(self.worlds)}")
        return world, local

    # ---- what the devices ask of a world ----------------------------------------------------
    def now_s(self) -> float:
        """The first leg's clock (every leg's runs on the same wall clock)."""
        return self.first.now_s()

    def wait_s(self, seconds: float) -> None:
        """Let time pass (a person doing something slowly)."""
        self.first.wait_s(seconds)

    @property
    def ground_params(self) -> GroundParams:
        """The rail's parameters (every leg's are the rig file's)."""
        return self.first.ground_params

    @property
    def clamped(self) -> bool:
        """Any foot clamped."""
        return any(w.clamped for w in self.worlds.values())

    def axis_lengths_mm(self) -> dict[str, float]:
        """Every leg's link lengths by axis name (``left.N``), mm."""
        return {
            f"{leg}.{link}": value * 1000.0
            for leg, world in self.worlds.items()
            for link, value in world.lengths.as_dict().items()
        }

    def set_lengths(self, **lengths_m: float) -> None:
        """``left.N=0.13`` sets one leg's link; a bare ``N=0.13`` (an operator moving the links
        by hand to a configuration) sets it on every leg."""
        for name, value in lengths_m.items():
            leg, link = split_name(name)
            targets = [self.world_of(name)[0]] if leg else list(self.worlds.values())
            for world in targets:
                world.set_lengths(**{link: value})

    def clamp(self) -> tuple[float, float]:
        """Clamp every foot (the first leg's foot position is returned)."""
        feet = [w.clamp() for w in self.worlds.values()]
        return feet[0]

    def release(self) -> None:
        """Release every foot."""
        for world in self.worlds.values():
            world.release()

    def engage_ground(self, surface_y_m: float, load: Load) -> None:
        """Lower the body onto the floor: every foot on the one carriage, the load behind it."""
        with self._lock:
            self.advance()
            floor = SharedFloor(self.ground_params, load, self.first.params.scale_sign)
            for world in self.worlds.values():
                world.engage_ground(surface_y_m, load, floor.foot(surface_y_m))
            self.floor = floor

    def clear_ground(self) -> None:
        """Lift the body off the floor, unhook the load."""
        with self._lock:
            for world in self.worlds.values():
                world.clear_ground()
            self.floor = None

    def set_foot_friction(self, static: float, kinetic: float) -> None:
        """Every foot's friction on its carriage."""
        for world in self.worlds.values():
            world.set_foot_friction(static, kinetic)

    def cable_tension_n(self) -> float:
        """The scale's cable to the load (zero with no load hooked)."""
        with self._lock:
            self.advance()
            return self.floor.rail.tension_n if self.floor is not None else 0.0

"""The worlds of a rig with several legs, as the devices they share see them.

A biped on its boom arm: each leg is a ``SimWorld`` of its own (its joints, its links, its foot on
its own rail carriage); the boom carries the body, so there is no balance to simulate. What the
legs share is seen through this: the ESP32 sets ``<leg>.<link>`` axes, the operator clamps,
releases, moves links and lowers the body onto the carriages of every leg, and the crane scale
hangs on the cable both carriages pull the one load by (a yoke): it reads the sum of the legs'
cable tensions, each carriage dragging its share of the load.
"""

from __future__ import annotations

from collections.abc import Mapping

from benchrig.errors import RigError
from benchrig.model.legs import split_name
from benchrig.sim.ground import GroundParams, Load
from benchrig.sim.world import SimWorld


class LegWorlds:
    """Every leg's world behind the shared devices (scale, ESP32, operator)."""

    def __init__(self, worlds: Mapping[str, SimWorld]) -> None:
        if not worlds:
            raise RigError("a rig with legs needs at least one leg")
        self.worlds = dict(worlds)
        self.first = next(iter(self.worlds.values()))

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
        """Lower the body onto the carriages: each foot on its own, the load shared by all."""
        share = Load(load.mass_kg / len(self.worlds), load.static_friction, load.kinetic_friction)
        for world in self.worlds.values():
            world.engage_ground(surface_y_m, share)

    def clear_ground(self) -> None:
        """Lift the body off every carriage."""
        for world in self.worlds.values():
            world.clear_ground()

    def set_foot_friction(self, static: float, kinetic: float) -> None:
        """Every foot's friction on its carriage."""
        for world in self.worlds.values():
            world.set_foot_friction(static, kinetic)

    def cable_tension_n(self) -> float:
        """The scale's cable: the sum of the carriages' cables joined on it."""
        return sum(w.cable_tension_n() for w in self.worlds.values())

"""The bench's horizontal rail under a walking foot: carriage, crane scale, dragged load, slip.

The leg hangs on its vertical rail (unlocked) above a carriage on the horizontal rail. Between
steps the leg rests on the rail's stop, which the operator sets so that the carriage's surface is
``engagement_m`` above the planned stance line. Below that surface the foot presses on the
carriage with a stiff contact whose force is capped at the leg's weight plus its preload: beyond
that the leg lifts off its stop and rides on the foot, so during the stance the normal force is
the weight and preload, not whatever the controller pushes.

Along the rail the foot holds the carriage through a stiff elastic contact (the rubber of the
foot) until the tangential force exceeds ``foot_static_friction`` x the normal force; then it
slides with ``foot_kinetic_friction`` until the two move together again. The carriage runs on a
one-way bearing: it moves only in the drag direction, as the ground moves under a walking robot,
so a foot that touches down or lifts off while swinging back scuffs on it instead of kicking
it back along the rail. The carriage pulls the
load through the crane scale and its cable, in series, so the scale reads the cable's tension:
zero while the cable is slack, up to the load's static friction while the load holds, the
load's kinetic friction (plus its inertia) while it slides. The carriage's own rolling friction
and inertia are felt by the foot, not by the scale.

Coordinates are the leg's (the paper's frame: x right, y up, metres); the load sits on the side
of the carriage away from ``drag_sign``: a foot pushing the carriage towards ``drag_sign`` x
tensions the cable (``drag_sign`` is the rig's scale sign). Integrated by the world at its own
small step; nothing here is thread-safe on its own (``SimWorld`` holds the lock).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from benchrig.errors import RigError, did_you_mean

STANDARD_GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class GroundParams:
    """The rail, the carriage and the leg's vertical rail (the rig file's ``sim: ground:``)."""

    leg_mass_kg: float = 1.2
    """Mass of the leg on its vertical rail (motors, links, stage)."""
    preload_n: float = 20.0
    """Extra downward force on the leg's vertical rail (a spring or a hung weight)."""
    foot_static_friction: float = 1.2
    """Foot on the carriage, rubber on rubber: sticking up to this x the normal force."""
    foot_kinetic_friction: float = 1.1
    """Sliding: this x the normal force."""
    carriage_mass_kg: float = 0.4
    carriage_friction: float = 0.005
    """Rolling friction of the carriage's linear bearing, x (normal force + its weight)."""
    engagement_m: float = 0.003
    """The carriage's surface above the stance line with the leg on its stop (more than the
    foot sags under the leg's weight, less than the swing's height)."""
    contact_stiffness_n_per_m: float = 3.0e4
    contact_damping_n_s_per_m: float = 30.0
    tangential_stiffness_n_per_m: float = 3.0e4
    """Shear stiffness of the foot's rubber while it sticks."""
    tangential_damping_n_s_per_m: float = 30.0
    cable_stiffness_n_per_m: float = 2.0e4
    """Crane scale, hook and cable in series."""
    cable_damping_n_s_per_m: float = 60.0
    stick_speed_m_s: float = 2e-3
    """Below this relative speed a sliding contact (foot or load) sticks again."""
    lowering_s: float = 0.4
    """The operator lowers the leg onto the carriage: its weight comes on over this time."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0.0):
                raise RigError(f"rig file sim.ground.{f.name}: {value!r} must be a number >= 0")
        if self.foot_kinetic_friction > self.foot_static_friction:
            raise RigError(
                "rig file sim.ground: foot_kinetic_friction "
                f"{self.foot_kinetic_friction:g} above foot_static_friction "
                f"{self.foot_static_friction:g}"
            )

    @property
    def normal_force_n(self) -> float:
        """What the foot carries in the stance: the leg's weight and the preload (N)."""
        return self.leg_mass_kg * STANDARD_GRAVITY_M_S2 + self.preload_n


@dataclass(frozen=True)
class Load:
    """What the carriage drags through the scale: a mass on a surface (no mass: no load)."""

    mass_kg: float = 0.0
    static_friction: float = 0.0
    kinetic_friction: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass_kg", "static_friction", "kinetic_friction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise RigError(f"load {name} {value!r} must be a number >= 0")
        if self.kinetic_friction > self.static_friction:
            raise RigError(
                f"load kinetic friction {self.kinetic_friction:g} above its static friction "
                f"{self.static_friction:g}"
            )

    @property
    def weight_n(self) -> float:
        """m g (N)."""
        return self.mass_kg * STANDARD_GRAVITY_M_S2


@dataclass(frozen=True)
class GroundEvent:
    """Something the rail saw happen: ``contact``, ``lift_off``, ``slip`` (start) or ``stick``."""

    t_s: float
    kind: str
    message: str


@dataclass(frozen=True)
class GroundReading:
    """The rail at one moment (``/sim/ground``): what a sensor on the carriage would see."""

    time_s: float  # since the foot was put on the carriage
    contact: bool
    slipping: bool
    normal_force_n: float
    foot_fx_n: float
    cable_tension_n: float
    carriage_position_m: float
    carriage_velocity_m_s: float
    load_position_m: float
    load_velocity_m_s: float
    load_sliding: bool
    slips: int
    slip_distance_m: float

    def message(self) -> dict[str, object]:
        """The ``/sim/ground`` message of this reading."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _sign(value: float) -> float:
    return 1.0 if value > 0.0 else -1.0 if value < 0.0 else 0.0


class RailGround:
    """Carriage, cable and load under the foot, stepped with the foot's motion."""

    def __init__(
        self, params: GroundParams, surface_y_m: float, load: Load, drag_sign: int
    ) -> None:
        self.params = params
        self.surface_y_m = surface_y_m
        self.load = load
        self.drag_sign = 1.0 if drag_sign >= 0 else -1.0
        self.t_s = 0.0
        self.carriage_x = self.carriage_v = 0.0
        self.load_x = self.load_v = 0.0  # along the rail, same axis as x
        self.load_sliding = False
        self.normal_n = 0.0
        self.tangential_n = 0.0  # the foot's force on the carriage along x
        self.tension_n = 0.0
        self.bristle_m = 0.0  # shear of the foot's rubber while it sticks
        self.contact = False
        self.slipping = False
        self.slips = 0
        self.slip_distance_m = 0.0
        self.events: list[GroundEvent] = []

    # ---- the foot on the carriage ------------------------------------------------------------
    def step(self, dt: float, foot_m: tuple[float, float], foot_v: tuple[float, float]) -> None:
        """Advance by ``dt`` with the foot at ``foot_m`` moving at ``foot_v`` (leg frame)."""
        self.t_s += dt
        self._normal(foot_m[1], foot_v[1])
        self._tangential(dt, foot_v[0] - self.carriage_v)
        self._cable()
        self._carriage(dt)
        self._load(dt)

    @property
    def carried_n(self) -> float:
        """The most the foot carries now: the weight and preload, once the leg is lowered."""
        p = self.params
        if p.lowering_s <= 0.0 or self.t_s >= p.lowering_s:
            return p.normal_force_n
        return p.normal_force_n * self.t_s / p.lowering_s

    def force_on_foot(self) -> tuple[float, float]:
        """What the carriage does to the foot (N, leg frame): the reaction to the foot's push."""
        return -self.tangential_n, self.normal_n

    def foot_force_n(self) -> tuple[float, float]:
        """The foot's force on the ground (N): F_x along the rail, F_y = -normal force."""
        return self.tangential_n, -self.normal_n

    def _normal(self, y: float, vy: float) -> None:
        p = self.params
        depth = self.surface_y_m - y
        if depth > 0.0:
            push = p.contact_stiffness_n_per_m * depth - p.contact_damping_n_s_per_m * vy
            self.normal_n = min(max(push, 0.0), self.carried_n)
        else:
            self.normal_n = 0.0
        touching = self.normal_n > 0.0
        if touching != self.contact:
            self.contact = touching
            self.bristle_m = 0.0
            if not touching:
                self._end_slip()
            word = "contact" if touching else "lift_off"
            text = "foot on the carriage" if touching else "foot off the carriage"
            self.events.append(GroundEvent(self.t_s, word, text))

    def _tangential(self, dt: float, v_rel: float) -> None:
        p = self.params
        if not self.contact:
            self.tangential_n = 0.0
            return
        if self.slipping:
            if abs(v_rel) < p.stick_speed_m_s:
                self._end_slip()
            else:
                self.slip_distance_m += abs(v_rel) * dt
                self.tangential_n = p.foot_kinetic_friction * self.normal_n * _sign(v_rel)
                self.bristle_m = self.tangential_n / max(p.tangential_stiffness_n_per_m, 1e-9)
                return
        self.bristle_m += v_rel * dt
        force = p.tangential_stiffness_n_per_m * self.bristle_m
        force += p.tangential_damping_n_s_per_m * v_rel
        grip = p.foot_static_friction * self.normal_n
        if abs(force) > grip:
            self.slipping = True
            self.slips += 1
            self.events.append(
                GroundEvent(
                    self.t_s,
                    "slip",
                    f"the foot slips on the carriage: |F_x| {abs(force):.1f} N above "
                    f"{p.foot_static_friction:g} x the normal force {self.normal_n:.1f} N",
                )
            )
            force = p.foot_kinetic_friction * self.normal_n * _sign(force)
            self.bristle_m = force / max(p.tangential_stiffness_n_per_m, 1e-9)
        self.tangential_n = force

    def _end_slip(self) -> None:
        if self.slipping:
            self.slipping = False
            self.events.append(
                GroundEvent(
                    self.t_s,
                    "stick",
                    f"the foot grips the carriage again ({self.slip_distance_m * 1000:.1f} mm "
                    "slid so far)",
                )
            )

    # ---- the carriage, the cable and the load -----------------------------------------------
    def _cable(self) -> None:
        """Tension of scale and cable: taut when the carriage is further towards ``drag_sign``
        than the load (they start just taut); a cable only pulls."""
        p = self.params
        if self.load.mass_kg <= 0.0:
            self.tension_n = 0.0
            return
        stretch = self.drag_sign * (self.carriage_x - self.load_x)
        rate = self.drag_sign * (self.carriage_v - self.load_v)
        if stretch <= 0.0:
            self.tension_n = 0.0
            return
        tension = p.cable_stiffness_n_per_m * stretch + p.cable_damping_n_s_per_m * rate
        self.tension_n = max(tension, 0.0)

    def _carriage(self, dt: float) -> None:
        p = self.params
        drive = self.tangential_n - self.drag_sign * self.tension_n
        rolling = p.carriage_friction * (self.normal_n + p.carriage_mass_kg * STANDARD_GRAVITY_M_S2)
        v = _coulomb_step(self.carriage_v, drive, rolling, p.carriage_mass_kg, dt)
        self.carriage_v = v if self.drag_sign * v >= 0.0 else 0.0  # the one-way bearing holds
        self.carriage_x += self.carriage_v * dt

    def _load(self, dt: float) -> None:
        load = self.load
        if load.mass_kg <= 0.0:
            return
        pull = self.drag_sign * self.tension_n
        if not self.load_sliding:
            if abs(pull) <= load.static_friction * load.weight_n:
                self.load_v = 0.0
                return
            self.load_sliding = True
        friction = load.kinetic_friction * load.weight_n
        self.load_v = _coulomb_step(self.load_v, pull, friction, load.mass_kg, dt)
        if self.load_v == 0.0:
            self.load_sliding = False
        self.load_x += self.load_v * dt

    # ---- what is seen ------------------------------------------------------------------------
    def reading(self) -> GroundReading:
        """The rail now."""
        return GroundReading(
            time_s=self.t_s,
            contact=self.contact,
            slipping=self.slipping,
            normal_force_n=self.normal_n,
            foot_fx_n=self.tangential_n,
            cable_tension_n=self.tension_n,
            carriage_position_m=self.carriage_x,
            carriage_velocity_m_s=self.carriage_v,
            load_position_m=self.load_x,
            load_velocity_m_s=self.load_v,
            load_sliding=self.load_sliding,
            slips=self.slips,
            slip_distance_m=self.slip_distance_m,
        )

    def drain_events(self) -> list[GroundEvent]:
        """The events since the last call, oldest first."""
        events, self.events = self.events, []
        return events


def _coulomb_step(v: float, force: float, friction: float, mass: float, dt: float) -> float:
    """One semi-implicit step of m dv/dt = force - friction sign(v): friction can stop a body
    but never reverse it, and holds it at rest while |force| is below it."""
    if mass <= 0.0:
        return 0.0
    if v == 0.0 and abs(force) <= friction:
        return 0.0
    direction = _sign(v) if v != 0.0 else _sign(force)
    v_new = v + (force - friction * direction) * dt / mass
    if v != 0.0 and _sign(v_new) != _sign(v):
        return 0.0  # friction stopped it within the step
    return v_new


def ground_params(given: object) -> GroundParams:
    """``GroundParams`` from the rig file's ``sim: ground:`` mapping; unknown keys refused."""
    if given is None:
        return GroundParams()
    if not isinstance(given, dict):
        raise RigError(f"rig file sim.ground: expected a mapping of parameters, got {given!r}")
    values: dict[str, object] = {str(k): v for k, v in given.items()}
    known = {f.name for f in fields(GroundParams)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise RigError(
            f"rig file sim.ground: unknown parameter {unknown[0]!r}"
            f"{did_you_mean(unknown[0], known)}; parameters: {', '.join(sorted(known))}"
        )
    numbers: dict[str, float] = {}
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise RigError(f"rig file sim.ground.{key}: {value!r} is not a number")
        numbers[key] = float(value)
    return GroundParams(**numbers)


__all__ = [
    "GroundEvent",
    "GroundParams",
    "GroundReading",
    "Load",
    "RailGround",
    "ground_params",
]


class FootOnFloor(RailGround):
    """One foot of several on a shared floor (``SharedFloor``): its own contact (normal force,
    grip, slip) against the floor's one carriage; the carriage, cable and load are the floor's,
    copied in after each of its steps so a reading shows them."""

    def __init__(self, floor: SharedFloor, surface_y_m: float) -> None:
        super().__init__(floor.params, surface_y_m, floor.load, int(floor.rail.drag_sign))
        self.floor = floor

    def step(self, dt: float, foot_m: tuple[float, float], foot_v: tuple[float, float]) -> None:
        """The foot's contact only: the floor moves once all the feet have pushed."""
        self.t_s += dt
        self._normal(foot_m[1], foot_v[1])
        self._tangential(dt, foot_v[0] - self.carriage_v)


class SharedFloor:
    """The ground under a walking body on a boom: one carriage (the floor moving under the
    body), one cable through the crane scale, one load, pushed by every foot in contact. The
    load is the body's: a foot alone in its stance drags all of it."""

    def __init__(self, params: GroundParams, load: Load, drag_sign: int) -> None:
        self.params = params
        self.load = load
        self.rail = RailGround(params, 0.0, load, drag_sign)
        self.feet: list[FootOnFloor] = []

    def foot(self, surface_y_m: float) -> FootOnFloor:
        """A new foot on the floor, its carriage surface at ``surface_y_m`` (its leg's frame)."""
        foot = FootOnFloor(self, surface_y_m)
        self.feet.append(foot)
        return foot

    def step(self, dt: float) -> None:
        """Move the carriage, cable and load by ``dt`` under the sum of the feet's pushes."""
        rail = self.rail
        rail.t_s += dt
        rail.tangential_n = sum(f.tangential_n for f in self.feet)
        rail.normal_n = sum(f.normal_n for f in self.feet)
        rail._cable()
        rail._carriage(dt)
        rail._load(dt)
        for f in self.feet:
            f.carriage_x, f.carriage_v = rail.carriage_x, rail.carriage_v
            f.load_x, f.load_v, f.load_sliding = rail.load_x, rail.load_v, rail.load_sliding
            f.tension_n = rail.tension_n

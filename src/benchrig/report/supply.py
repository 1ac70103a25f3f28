"""Which limit bounded the torque in a repeat: the commanded phase current, or the supply.

The motors hold the commanded current unless their shared supply cannot deliver it. At stall
the supply delivers each motor's copper loss 3/2 R I² and each driver's quiescent draw
(``benchrig.plan.PlanSupply``), so the reported phase currents give the supply's current. A
repeat whose currents fall short of the command with the supply at its limit was bound by the
supply; short of the command with the supply below its limit is said as unexplained (a driver
limit, an error code, a fault), never guessed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

from benchrig.plan import PlanSupply

#: The reported current holds the command within max(this, COMMAND_REL x command).
COMMAND_ABS_A = 0.02
COMMAND_REL = 0.02
#: The supply is at its limit from this fraction of it on.
SUPPLY_AT_LIMIT = 0.95

BoundBy = Literal["command", "supply", "unexplained"]


@dataclass(frozen=True)
class TorqueBound:
    """What bounded the torque of one repeat, with the currents that show it."""

    bound_by: BoundBy
    commanded_current_a: dict[str, float]  # magnitudes, per motor
    reported_current_a: dict[str, float]  # mean magnitudes over the sampled windows
    supply_current_a: float | None  # the supply's current at stall from the reported currents
    supply_limit_a: float | None

    def text(self) -> str:
        """The finding in words."""
        reported = ", ".join(f"{m} {v:.2f} A" for m, v in self.reported_current_a.items())
        supply = ""
        if self.supply_current_a is not None and self.supply_limit_a is not None:
            supply = f"; supply {self.supply_current_a:.2f} A of its {self.supply_limit_a:g} A"
        commanded = max(self.commanded_current_a.values(), default=0.0)
        match self.bound_by:
            case "command":
                head = f"the commanded current ({commanded:g} A) bound the torque"
            case "supply":
                head = "the supply's current limit bound the torque (below the command)"
            case _:
                head = f"the currents fell short of the commanded {commanded:g} A, unexplained"
        return f"{head}: reported {reported}{supply}"


def torque_bound(
    commanded_a: Mapping[str, float],
    reported_a: Mapping[str, float],
    supply: PlanSupply | None,
) -> TorqueBound:
    """What bounded the torque: ``commanded_a`` and ``reported_a`` per motor (signs ignored)."""
    commanded = {m: abs(v) for m, v in commanded_a.items()}
    reported = {m: abs(v) for m, v in reported_a.items()}
    held = all(
        reported.get(m, 0.0) >= c - max(COMMAND_ABS_A, COMMAND_REL * c)
        for m, c in commanded.items()
    )
    drawn = supply.stall_current_a(reported) if supply is not None else None
    limit = supply.current_limit_a if supply is not None else None
    bound: BoundBy = "command"
    if not held:
        at_limit = drawn is not None and limit is not None and drawn >= SUPPLY_AT_LIMIT * limit
        bound = "supply" if at_limit else "unexplained"
    return TorqueBound(bound, commanded, reported, _finite(drawn), limit)


def _finite(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None

"""The as-built twin of the calibration tests: its faults, its true values, its quick rig."""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

#: The as-built twin: a torque constant 15 % below the firmware's, 0.05 N·m of static friction
#: on both joints (the rig file says 0 ± 0.02), motor A's true offset 0.5° more than the rig's.
FAULTS = ["torque_constant_error=0.85", "friction=0.05", "offset_error=A:0.5deg"]
RIG_KT = 0.78
TRUE = {
    "torque_constant_nm_per_a": RIG_KT * 0.85,
    "friction_nm": 0.05,
    "offset_rad.A": math.radians(-90.0 + 0.5),
    "offset_rad.D": math.radians(-90.0),
}


@dataclass(frozen=True)
class TwinLogs:
    """The calibration run's log, a pull run's log on the same twin, and their rig file."""

    calibration: Path
    pull: Path
    rig: Path


def quick_rig(folder: Path) -> Path:
    """The simulated rig with a scale that settles in 20 ms (short holds suffice)."""
    text = resources.files("benchrig.data").joinpath("sim-rig.yaml").read_text(encoding="utf-8")
    text = text.replace("\nsim:\n", "\nsim:\n  scale: {settle_time_constant_s: 0.02}\n", 1)
    rig = folder / "rig.yaml"
    rig.write_text(text, encoding="utf-8")
    return rig

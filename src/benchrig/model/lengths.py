"""Link lengths of the five-bar leg as a validated value object, and the paper's nine presets."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, replace
from typing import cast

import numpy as np
from numpy.typing import NDArray

from benchrig.errors import GeometryError

FloatArray = NDArray[np.float64]
LINK_NAMES: tuple[str, ...] = ("A", "B", "C", "D", "E", "N")


@dataclass(frozen=True)
class LinkLengths:
    """Lengths of links A, B, C, D, E and the ground link N, in metres.

    A and D are the driven links (motors at A_o = (0, 0) and D_o = (N, 0)), B and C the passive
    links meeting at E_o, E the ankle extension of C carrying the foot, N the ground link.
    """

    A: float
    B: float
    C: float
    D: float
    E: float
    N: float

    def __post_init__(self) -> None:
        for name in LINK_NAMES:
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise GeometryError(
                    f"link length {name} must be a finite number of metres, got {value!r}"
                )
            object.__setattr__(self, name, float(value))
        for name in ("A", "B", "C", "D"):
            if getattr(self, name) <= 0.0:
                raise GeometryError(
                    f"link length {name} = {getattr(self, name):g} m: must be > 0 (A, B, C, D "
                    "carry the loop)"
                )
        for name in ("E", "N"):
            if getattr(self, name) < 0.0:
                raise GeometryError(f"link length {name} = {getattr(self, name):g} m: must be >= 0")

    def with_overrides(self, **lengths_m: float) -> LinkLengths:
        """A copy with some lengths replaced (metres), e.g. ``with_overrides(N=0.2)``."""
        unknown = [k for k in lengths_m if k not in LINK_NAMES]
        if unknown:
            raise GeometryError(f"unknown link {unknown[0]!r}: links are {', '.join(LINK_NAMES)}")
        return replace(self, **lengths_m)

    def as_dict(self) -> dict[str, float]:
        """Lengths by link name, in metres."""
        return asdict(self)

    @property
    def foot_arm_m(self) -> float:
        """Distance from the elbow C_o to the foot E_F: link C plus the ankle extension E."""
        return self.C + self.E


@dataclass(frozen=True)
class LengthArrays:
    """Link lengths as arrays (one geometry per element), for evaluating many geometries in one
    vectorised call (perturbed draws, a batch of designs). Not validated: a perturbed zero-length
    link may go slightly negative, which the formulas read as an offset the other way. Pass it
    where a ``LinkLengths`` is expected through ``as_lengths``."""

    A: FloatArray | float
    B: FloatArray | float
    C: FloatArray | float
    D: FloatArray | float
    E: FloatArray | float
    N: FloatArray | float

    @property
    def foot_arm_m(self) -> FloatArray | float:
        """C + E per geometry."""
        return self.C + self.E

    def as_lengths(self) -> LinkLengths:
        """This batch typed as ``LinkLengths`` for the model functions (which only read the
        attributes elementwise and broadcast them against the poses)."""
        return cast(LinkLengths, self)


_BASE_CM = {"A": 10.0, "B": 20.0, "C": 20.0, "D": 10.0, "E": 5.0, "N": 10.0}
_RETRACTED_CM = {"AD": 5.0, "BC": 15.0, "E": 0.0, "N": 0.0}
_ELONGATED_CM = {"AD": 15.0, "BC": 30.0, "E": 10.0, "N": 20.0}


def _preset(change: dict[str, float]) -> LinkLengths:
    cm = dict(_BASE_CM)
    cm.update(change)
    return LinkLengths(**{k: v / 100.0 for k, v in cm.items()})


def _pair(group: str, value_cm: float) -> dict[str, float]:
    return dict.fromkeys(group, value_cm)


PRESETS: dict[str, LinkLengths] = {"baseline": _preset({})}
for _group in ("AD", "BC", "E", "N"):
    PRESETS[f"retracted-{_group}"] = _preset(_pair(_group, _RETRACTED_CM[_group]))
    PRESETS[f"elongated-{_group}"] = _preset(_pair(_group, _ELONGATED_CM[_group]))

#: "Summary of Workspace Sizes" of the paper, m^2, by preset name.
PAPER_WORKSPACE_AREAS_M2: dict[str, float] = {
    "baseline": 0.0902,
    "retracted-AD": 0.0291,
    "elongated-AD": 0.1247,
    "retracted-BC": 0.0667,
    "elongated-BC": 0.1336,
    "retracted-E": 0.0671,
    "elongated-E": 0.1124,
    "retracted-N": 0.1251,
    "elongated-N": 0.0639,
}

PRESET_ORDER: tuple[str, ...] = tuple(PAPER_WORKSPACE_AREAS_M2)


def preset(name: str) -> LinkLengths:
    """The named preset of the paper; an unknown name raises with the closest match."""
    try:
        return PRESETS[name]
    except KeyError:
        hint = difflib.get_close_matches(name, PRESETS, n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise GeometryError(
            f"unknown configuration {name!r}{tip}; presets are {', '.join(PRESET_ORDER)}"
        ) from None


def resolve_lengths(
    config: str | None = None, overrides: Mapping[str, float] | None = None
) -> LinkLengths:
    """A preset (default ``baseline``) with single-length overrides in metres applied."""
    lengths = preset(config or "baseline")
    return lengths.with_overrides(**dict(overrides)) if overrides else lengths

"""The design space of a sweep: a base preset, ranges of link lengths, and the settings every
design is scored with. Lengths are kept as integer micrometres, so a design that names a preset's
lengths has exactly that preset's floats (``um / 1e6`` and ``cm / 100`` round the same decimal)."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray

from benchrig.errors import InputError
from benchrig.model import LINK_NAMES, LinkLengths, preset
from benchrig.units import parse_quantity

IntArray = NDArray[np.int64]
#: Designs in one sweep at most: the product is materialised (48 bytes a design).
MAX_DESIGNS = 5_000_000
_UM_PER_M = 1_000_000


def to_um(length_m: float) -> int:
    """A length in whole micrometres."""
    return round(length_m * _UM_PER_M)


@dataclass(frozen=True)
class Vary:
    """One varied link: values from ``start_um`` to ``stop_um`` inclusive by ``step_um``."""

    link: str
    start_um: int
    stop_um: int
    step_um: int

    @property
    def values_um(self) -> IntArray:
        """Every value of the range, in micrometres."""
        return np.arange(self.start_um, self.stop_um + 1, self.step_um, dtype=np.int64)

    def text(self) -> str:
        """The range as the command line writes it, in millimetres."""
        mm = [f"{v / 1000:g}mm" for v in (self.start_um, self.stop_um, self.step_um)]
        return f"{self.link}=" + ":".join(mm)


def parse_vary(text: str) -> Vary:
    """``"A=5cm:15cm:1cm"`` -> the range of link A (bare numbers are metres)."""
    link, sep, rest = text.partition("=")
    link = link.strip().upper()
    if not sep or link not in LINK_NAMES:
        raise InputError(
            f"--vary {text!r}: expected LINK=START:STOP:STEP with LINK one of "
            f"{', '.join(LINK_NAMES)}, e.g. A=5cm:15cm:1cm"
        )
    parts = rest.split(":")
    if len(parts) != 3:
        raise InputError(f"--vary {text!r}: expected START:STOP:STEP, e.g. {link}=5cm:15cm:1cm")
    start, stop, step = (to_um(parse_quantity(p.strip(), "length")) for p in parts)
    if step <= 0:
        raise InputError(f"--vary {text!r}: the step must be > 0, got {step / 1000:g} mm")
    if stop < start:
        raise InputError(f"--vary {text!r}: the stop is below the start")
    minimum = 1 if link in ("A", "B", "C", "D") else 0
    if start < minimum:
        allowed = "> 0" if minimum else ">= 0"
        raise InputError(f"--vary {text!r}: link {link} must be {allowed}, got {start / 1000:g} mm")
    return Vary(link, start, stop - (stop - start) % step, step)


@dataclass(frozen=True)
class SweepSettings:
    """How every design is scored: grid step, stance stride, ceiling, clearance, direction."""

    resolution_m: float = 0.002
    stride_m: float = 0.08
    kappa_max: float = 6.0
    clearance_m: float = 0.03
    direction: int = -1
    refine_stance: bool = False
    mode: str = "-+"

    def as_dict(self) -> dict[str, object]:
        """The settings by name (JSON-ready), for the dataset's metadata."""
        return asdict(self)


@dataclass(frozen=True)
class DesignSpace:
    """The base geometry and the varied links: the cartesian product, in link order A..N."""

    base: str
    varies: tuple[Vary, ...]
    base_um: dict[str, int] = field(default_factory=dict)

    @classmethod
    def build(cls, base: str, varies: Sequence[Vary]) -> DesignSpace:
        """Check the base preset and that no link is varied twice."""
        links = [v.link for v in varies]
        twice = sorted({link for link in links if links.count(link) > 1})
        if twice:
            raise InputError(f"--vary names link {twice[0]} twice")
        base_lengths = preset(base)
        ordered = tuple(sorted(varies, key=lambda v: LINK_NAMES.index(v.link)))
        space = cls(base, ordered, {k: to_um(v) for k, v in base_lengths.as_dict().items()})
        if space.size > MAX_DESIGNS:
            raise InputError(f"the sweep has {space.size:,} designs; at most {MAX_DESIGNS:,}")
        return space

    @property
    def size(self) -> int:
        """Number of designs."""
        return math.prod(v.values_um.size for v in self.varies)

    def lengths_um(self) -> IntArray:
        """Every design's lengths (designs x links A..N), micrometres, id = row."""
        table = np.empty((self.size, len(LINK_NAMES)), dtype=np.int64)
        for j, link in enumerate(LINK_NAMES):
            table[:, j] = self.base_um[link]
        if self.varies:
            grids = np.meshgrid(*(v.values_um for v in self.varies), indexing="ij")
            for vary, values in zip(self.varies, grids, strict=True):
                table[:, LINK_NAMES.index(vary.link)] = values.ravel()
        return table

    def describe(self) -> dict[str, object]:
        """The space as JSON-ready metadata (what a resumed sweep must match)."""
        return {"base": self.base, "vary": [v.text() for v in self.varies], "designs": self.size}


def lengths_of(row_um: Sequence[int] | IntArray) -> LinkLengths:
    """A design's LinkLengths from its micrometre row (A..N)."""
    return LinkLengths(*(int(v) / _UM_PER_M for v in row_um))


def batches(ids: IntArray, size: int) -> Iterator[IntArray]:
    """Consecutive runs of at most ``size`` design ids."""
    for start in range(0, ids.size, size):
        yield ids[start : start + size]

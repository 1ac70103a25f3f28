"""Colours, sizes and the colour map of the views: the paper's link colours, one place.

The link colours are those of ``benchrig.plots`` (A red, D blue, B yellow, C green, N grey,
E purple), so a PNG figure and the Rerun view of the same leg look alike.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from benchrig.plots.model_plots import LINK_COLOURS

#: Order of the six link strips of ``/leg/links`` (ground link first, foot extension last).
LINK_ORDER: tuple[str, ...] = ("N", "A", "D", "B", "C", "E")
#: Order of the five joints of ``/leg/joints``.
JOINT_ORDER: tuple[str, ...] = ("A_o", "D_o", "B_o", "C_o", "E_o")

#: Foot force arrows: metres of arrow per newton (100 N draws 10 cm, the size of a link).
ARROW_M_PER_N = 0.001

#: Draw order in the 2D view: the heat map at the back, the foot and its forces in front.
DRAW_MAP = -20.0
DRAW_OUTLINE = -10.0
DRAW_STANCE = -5.0
DRAW_LINKS = 10.0
DRAW_JOINTS = 20.0
DRAW_FORCES = 25.0
DRAW_FOOT = 30.0

#: Line and point sizes in UI points (independent of zoom).
LINK_WIDTH_UI = 4.0
OUTLINE_WIDTH_UI = 1.5
JOINT_RADIUS_UI = 4.0
FOOT_RADIUS_UI = 6.0
ARROW_RADIUS_UI = 2.5


def rgb(hex_colour: str) -> tuple[int, int, int]:
    """``"#d62728"`` as (214, 39, 40)."""
    value = hex_colour.lstrip("#")
    return int(value[0:2], 16), int(value[2:4], 16), int(value[4:6], 16)


LINK_RGB: dict[str, tuple[int, int, int]] = {k: rgb(v) for k, v in LINK_COLOURS.items()}
# The viewer's background is dark: joints, foot and outline are light.
JOINT_RGB = (235, 235, 235)
FOOT_MEASURED_RGB = (255, 255, 255)
FOOT_TARGET_RGB = (255, 127, 14)
FORCE_PREDICTED_RGB = (255, 127, 14)
FORCE_MEASURED_RGB = (23, 190, 207)
OUTLINE_RGB = (215, 215, 215)
STANCE_RGB = (255, 127, 14)

#: Per motor: (commanded, reported) series colours.
MOTOR_RGB: dict[str, tuple[tuple[int, int, int], tuple[int, int, int]]] = {
    "A": ((255, 152, 150), rgb(LINK_COLOURS["A"])),
    "D": ((158, 202, 225), rgb(LINK_COLOURS["D"])),
}
DEFAULT_MOTOR_RGB = ((200, 200, 200), (90, 90, 90))
SCALE_MEASURED_RGB = FORCE_MEASURED_RGB
SCALE_PREDICTED_RGB = (255, 127, 14)
STAGE_RGB: dict[str, tuple[int, int, int]] = {
    "N": rgb(LINK_COLOURS["N"]),
    "B": rgb(LINK_COLOURS["B"]),
    "C": rgb(LINK_COLOURS["C"]),
}

#: Nine anchors of matplotlib's viridis (equally spaced), enough for a smooth heat map.
_VIRIDIS = np.array(
    [
        (0x44, 0x01, 0x54),
        (0x47, 0x2D, 0x7B),
        (0x3B, 0x52, 0x8B),
        (0x2C, 0x72, 0x8E),
        (0x21, 0x91, 0x8C),
        (0x28, 0xAE, 0x80),
        (0x5E, 0xC9, 0x62),
        (0xAD, 0xDC, 0x30),
        (0xFD, 0xE7, 0x25),
    ],
    dtype=np.float64,
)


def heat_colours(
    values: NDArray[np.float64], low: float, high: float, alpha: int = 200
) -> NDArray[np.uint8]:
    """RGBA (..., 4) of ``values`` on viridis between ``low`` and ``high``; NaN transparent."""
    finite = np.isfinite(values)
    span = high - low if high > low else 1.0
    share = np.clip(np.where(finite, (values - low) / span, 0.0), 0.0, 1.0)
    position = share * (len(_VIRIDIS) - 1)
    anchors = np.arange(len(_VIRIDIS), dtype=np.float64)
    channels = [np.interp(position, anchors, _VIRIDIS[:, c]) for c in range(3)]
    rgba = np.empty((*values.shape, 4), dtype=np.uint8)
    for c in range(3):
        rgba[..., c] = np.rint(channels[c]).astype(np.uint8)
    rgba[..., 3] = np.where(finite, alpha, 0).astype(np.uint8)
    return rgba


def colour_range(values: NDArray[np.float64]) -> tuple[float, float]:
    """The 1st and 97th percentiles of the finite values (the plots' choice), or (0, 1)."""
    finite = values[np.isfinite(values)]
    if not finite.size:
        return 0.0, 1.0
    low, high = np.percentile(finite, [1.0, 97.0])
    return float(low), float(high)

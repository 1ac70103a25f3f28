"""What every report figure shares: one fixed style, a fixed layout, reproducible bytes.

Figures are drawn under ``STYLE``: DejaVu Sans (bundled with matplotlib) drawn as paths, a
fixed hash salt for SVG ids and no date in the metadata, so the same data always gives the
same bytes. Axes are placed at fixed margins in inches instead of by a layout engine (the
constrained layout drew every figure twice). Labels coming from protocols or logs go through
``plot_text`` (no mathtext). Matplotlib is imported on first use, not with this module.
"""

from __future__ import annotations

import io
import re
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, cast

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

ImageFormat = Literal["svg", "png"]

#: The style every report figure is drawn in (part of what makes the bytes reproducible).
STYLE: dict[str, Any] = {
    "svg.hashsalt": "benchrig-report",
    "svg.fonttype": "path",
    "svg.image_inline": True,
    "font.family": ["DejaVu Sans"],
    "font.size": 9.0,
    "figure.dpi": 100.0,
    "savefig.dpi": 100.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "path.simplify": True,
    "legend.fontsize": 8.0,
}
MEDIA_TYPES: dict[ImageFormat, str] = {"svg": "image/svg+xml", "png": "image/png"}

#: Control characters: XML (and so SVG, whose comments repeat each label) cannot hold them.
_CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def plot_text(value: object) -> str:
    """A label from a protocol or a log as literal text: one line, ``$`` escaped (no
    mathtext), control characters replaced by U+FFFD."""
    return _CONTROL.sub("\ufffd", " ".join(str(value).split())).replace("$", r"\$")


@contextmanager
def report_style() -> Iterator[None]:
    """Draw and save inside this: the report style, and no warnings about missing glyphs."""
    import matplotlib

    with matplotlib.rc_context(cast(Any, STYLE)), warnings.catch_warnings():
        # A name in a script DejaVu Sans lacks draws boxes; that is not an error of the report.
        warnings.filterwarnings("ignore", message=r"Glyph \d+ .*missing from", category=UserWarning)
        yield


@dataclass(frozen=True)
class Margins:
    """Space around an axes, inches: for tick labels, axis labels, a title, a legend."""

    left: float
    right: float
    bottom: float
    top: float


def load_matplotlib() -> None:
    """Import what drawing a report figure needs (most of a second), ahead of the first one."""
    import matplotlib.backends.backend_svg
    import matplotlib.figure  # noqa: F401


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure with no layout engine (axes go where ``place_axes`` puts them)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in))


def place_axes(fig: Figure, margins: Margins, *, right_of: float = 0.0) -> Axes:
    """An axes filling the figure less ``margins`` (and ``right_of`` inches kept free)."""
    width, height = fig.get_size_inches()
    return fig.add_axes(
        (
            margins.left / width,
            margins.bottom / height,
            1.0 - (margins.left + margins.right + right_of) / width,
            1.0 - (margins.bottom + margins.top) / height,
        )
    )


def render(fig: Figure, image_format: ImageFormat) -> bytes:
    """The figure as SVG or PNG bytes, without a date or software stamp (in the style)."""
    buffer = io.BytesIO()
    stamp: dict[str, Any] = {"Date": None} if image_format == "svg" else {"Software": None}
    fig.savefig(buffer, format=image_format, metadata=stamp)
    return buffer.getvalue()

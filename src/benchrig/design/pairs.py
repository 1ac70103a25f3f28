"""Morphing pairs: two designs a leg can switch between by changing only its actuated links,
one for search (large workspace) and one for rescue (high stance force), with the trade-off."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from benchrig.design.evaluate import STATUS_OK, score_geometries
from benchrig.design.pareto import AREA, FORCE
from benchrig.design.space import SweepSettings
from benchrig.errors import InputError
from benchrig.model import LINK_NAMES, preset

#: The paper's morphing leg: N, B and C actuated; search with B, C extended and N retracted,
#: rescue with B, C retracted and N extended (its preset extremes), A, D, E at baseline.
PAPER_ACTUATED = ("N", "B", "C")
PAPER_SEARCH_CM = {"B": 30.0, "C": 30.0, "N": 0.0}
PAPER_RESCUE_CM = {"B": 15.0, "C": 15.0, "N": 20.0}


def parse_actuated(text: str) -> tuple[str, ...]:
    """``"N,B,C"`` -> ("N", "B", "C"), checked against the link names."""
    links = tuple(part.strip().upper() for part in text.split(",") if part.strip())
    unknown = [link for link in links if link not in LINK_NAMES]
    if not links or unknown:
        raise InputError(
            f"--actuated {text!r}: expected links among {', '.join(LINK_NAMES)}, e.g. N,B,C"
        )
    return links


def _lengths_text(row: Any, links: Sequence[str]) -> str:
    return " ".join(f"{link}={row[f'{link}_m'] * 100:g}" for link in links) + " cm"


def _pair_row(
    source: str, fixed: Any, search: Any, rescue: Any, actuated: Sequence[str]
) -> dict[str, Any]:
    kept = [link for link in LINK_NAMES if link not in actuated]
    return {
        "source": source,
        "fixed": _lengths_text(fixed, kept) if kept else "-",
        "search": _lengths_text(search, actuated),
        "rescue": _lengths_text(rescue, actuated),
        "search_area_m2": float(search[AREA]),
        "search_fx_per_nm": float(search[FORCE]),
        "rescue_area_m2": float(rescue[AREA]),
        "rescue_fx_per_nm": float(rescue[FORCE]),
        "area_gain": float(search[AREA] / rescue[AREA]),
        "force_gain": float(rescue[FORCE] / search[FORCE]),
    }


def morphing_pairs(
    frame: Any, actuated: Sequence[str] = PAPER_ACTUATED, top: int = 10
) -> list[dict[str, Any]]:
    """Per group of designs sharing every non-actuated link, the pair (largest area, largest
    stance force); the ``top`` pairs by the product of their area and force gains."""
    ok = frame[frame["status"] == STATUS_OK]
    kept = [f"{link}_m" for link in LINK_NAMES if link not in actuated]
    groups = ok.groupby(kept, sort=True) if kept else [((), ok)]
    rows = []
    for _, group in groups:
        search = group.loc[group[AREA].idxmax()]
        rescue = group.loc[group[FORCE].idxmax()]
        if search["design_id"] == rescue["design_id"]:
            continue  # one design is best at both: nothing to morph between
        rows.append(_pair_row("sweep", search, search, rescue, actuated))
    rows.sort(key=lambda r: -(r["area_gain"] * r["force_gain"]))
    return rows[:top]


def paper_pair(settings: SweepSettings) -> dict[str, Any]:
    """The paper's own pair (N, B, C actuated), scored with the sweep's settings."""
    base = preset("baseline")
    rows = score_geometries(
        settings,
        [
            base.with_overrides(**{k: v / 100.0 for k, v in change.items()})
            for change in (PAPER_SEARCH_CM, PAPER_RESCUE_CM)
        ],
    )
    search, rescue = rows.iloc[0], rows.iloc[1]
    if search["status"] != STATUS_OK or rescue["status"] != STATUS_OK:
        reason = search["reason"] or rescue["reason"]
        raise InputError(f"the paper's pair cannot be scored with these settings: {reason}")
    return _pair_row("paper", search, search, rescue, PAPER_ACTUATED)

"""The trade-off of a sweep: the Pareto front of usable workspace area against stance force,
the designs a user might pick for search (area) and rescue (force), and its figure."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from benchrig.design.evaluate import LENGTH_COLUMNS, STATUS_OK, score_geometries
from benchrig.design.space import SweepSettings
from benchrig.model import PRESET_ORDER, preset

AREA, FORCE = "area_m2", "stance_mean_fx_per_nm"


def pareto_mask(area: NDArray[np.float64], force: NDArray[np.float64]) -> NDArray[np.bool_]:
    """True for the designs no other design beats on both area and force (both maximised)."""
    order = np.lexsort((-force, -area))  # by area descending, ties by force descending
    mask = np.zeros(area.size, dtype=bool)
    best_force = -np.inf
    for i in order:
        if force[i] > best_force:
            mask[i] = True
            best_force = force[i]
    return mask


def front(frame: Any) -> Any:
    """The ok designs on the Pareto front, by area descending."""
    ok = frame[frame["status"] == STATUS_OK]
    mask = pareto_mask(ok[AREA].to_numpy(float), ok[FORCE].to_numpy(float))
    return ok[mask].sort_values(AREA, ascending=False)


def picks(frame: Any) -> dict[str, Any]:
    """The front's two ends: ``search`` (largest area) and ``rescue`` (largest stance force)."""
    edge = front(frame)
    if edge.empty:
        return {}
    return {"search": edge.iloc[0], "rescue": edge.iloc[-1]}


def preset_rows(settings: SweepSettings) -> Any:
    """The paper's nine presets scored with the sweep's settings, as a frame with a ``name``."""
    rows = score_geometries(settings, [preset(n) for n in PRESET_ORDER])
    rows.insert(0, "name", list(PRESET_ORDER))
    return rows


def save_pareto_plot(frame: Any, presets: Any, path: Path) -> Path:
    """Area against stance force: every ok design, the front, the presets, the two picks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = frame[frame["status"] == STATUS_OK]
    edge = front(frame)
    fig, ax = plt.subplots(figsize=(8.0, 5.5), dpi=120)
    ax.scatter(ok[AREA], ok[FORCE], s=6, color="0.75", label=f"designs ({len(ok)} ok)")
    ax.plot(edge[AREA], edge[FORCE], "-o", ms=3, color="tab:blue", label="Pareto front")
    shown = presets[presets["status"] == STATUS_OK]
    ax.scatter(
        shown[AREA], shown[FORCE], marker="*", s=90, color="tab:orange", label="paper presets"
    )
    for _, row in shown.iterrows():
        ax.annotate(
            str(row["name"]),
            (row[AREA], row[FORCE]),
            fontsize=7,
            xytext=(4, 3),
            textcoords="offset points",
        )
    for label, row in picks(frame).items():
        lengths = " ".join(f"{c[0]}{row[c] * 100:g}" for c in LENGTH_COLUMNS)
        ax.annotate(
            f"{label}: {lengths} cm",
            (row[AREA], row[FORCE]),
            fontsize=8,
            xytext=(10, -14 if label == "search" else 10),
            textcoords="offset points",
            arrowprops={"arrowstyle": "->", "color": "tab:red"},
            color="tab:red",
        )
    ax.set_xlabel("usable workspace area (m²)")
    ax.set_ylabel("best-stance mean max |F_x| (N per N·m)")
    ax.set_title("Design sweep: workspace against stance force")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)
    return path

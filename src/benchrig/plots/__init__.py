"""Static figures (matplotlib, PNG) of the model and of runs, for the CLI and the reports."""

from benchrig.plots.model_plots import (
    LINK_COLOURS,
    draw_linkage,
    draw_map,
    save_force_maps,
    save_workspace_plot,
)

__all__ = ["LINK_COLOURS", "draw_linkage", "draw_map", "save_force_maps", "save_workspace_plot"]

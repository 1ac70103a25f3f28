"""Rerun views of the bench: live during a run, rebuilt from any log, and of the model alone.

- ``RerunSink(target, plan=...)``: a live sink for ``RunOptions.extra_sinks`` (batched, its own
  thread); ``ViewerTarget.from_cli(view=, save=, connect=)`` builds its target.
- ``rebuild_from_log(log, save=, spawn=, connect=)``: the same views from the MCAP alone.
- ``show_model(configs, target)``: workspace, force maps, stances and the leg for the presets.
- ``read_rrd(path)``: a recording read back as plain rows (tests, checks).

Live and rebuilt recordings share one translation layer (``Translator``) and one blueprint, so
they hold the same entities (``benchrig.viz.paths``) with the same values.
"""

from benchrig.viz import paths
from benchrig.viz.blueprint import model_blueprint, run_blueprint
from benchrig.viz.context import RunContext
from benchrig.viz.live import LiveStats, RerunSink
from benchrig.viz.model_view import ModelViewOptions, PresetSummary, show_model
from benchrig.viz.readback import RrdContents, read_rrd
from benchrig.viz.rebuild import RebuildResult, log_batches, rebuild_from_log
from benchrig.viz.stream import Recording, ViewerError, ViewerTarget, open_recording
from benchrig.viz.translate import Translator, ViewOptions

__all__ = [
    "LiveStats",
    "ModelViewOptions",
    "PresetSummary",
    "RebuildResult",
    "Recording",
    "RerunSink",
    "RrdContents",
    "RunContext",
    "Translator",
    "ViewOptions",
    "ViewerError",
    "ViewerTarget",
    "log_batches",
    "model_blueprint",
    "open_recording",
    "paths",
    "read_rrd",
    "rebuild_from_log",
    "run_blueprint",
    "show_model",
]

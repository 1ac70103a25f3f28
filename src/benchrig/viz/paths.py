"""Entity paths and the timeline of benchrig's Rerun recordings: the contract of the views.

A recording made live and one rebuilt from the MCAP log use exactly these paths, so a blueprint,
a test or a person can rely on them. Positions are in the paper's frame (metres, y up); the
``/leg`` entity carries a y-flip so the 2D view (y down on screen) shows the foot below.
"""

from __future__ import annotations

#: The run's own clock: MCAP log time (ns since the UNIX epoch) as a timestamp timeline.
TIMELINE = "log_time"
#: The sequence timeline of the model view (``benchrig sim view``): one step per leg pose.
POSE_TIMELINE = "pose"

LEG = "/leg"
LEG_LINKS = "/leg/links"
LEG_JOINTS = "/leg/joints"
FOOT_MEASURED = "/leg/foot/measured"
FOOT_TARGET = "/leg/foot/target"
FORCE_PREDICTED = "/leg/force/predicted"
FORCE_MEASURED = "/leg/force/measured"
WORKSPACE_OUTLINE = "/leg/workspace/outline"
WORKSPACE_MAP = "/leg/workspace/max_fx"
STANCE = "/leg/stance"

SCALE_MEASURED = "/scale/force/measured"
SCALE_PREDICTED = "/scale/force/predicted"

STEP_LANE = "/protocol/step"
CONFIGURATION_LANE = "/protocol/configuration"
REPEAT_LANE = "/protocol/repeat"
PROMPT_LANE = "/protocol/prompt"

LOG_PROTOCOL = "/log/protocol"
LOG_EVENTS = "/log/events"
#: Run start and end: only in recordings rebuilt from a log (the recorder writes these two
#: messages itself, so a live sink never sees them unless the runner forwards them).
LOG_RUN = "/log/run"

MODEL = "/model"


#: How far apart the legs of a rig with legs are drawn, side by side (m, in the leg's frame).
LEG_SPACING_M = 0.5


def leg(name: str, item: str) -> str:
    """``/leg/<item>`` of the one leg (``leg("", "links")``), ``/leg/<name>/<item>`` of one of
    several, each drawn ``LEG_SPACING_M`` right of the one before."""
    return f"{LEG}/{name}/{item}" if name else f"{LEG}/{item}"


def motor(name: str, quantity: str) -> str:
    """``/motor/<name>/<quantity>``, e.g. ``motor("A", "current/reported")``."""
    return f"/motor/{name}/{quantity}"


def stage(axis: str, quantity: str) -> str:
    """``/stage/<axis>/<quantity>``, e.g. ``stage("N", "position")`` (mm)."""
    return f"/stage/{axis}/{quantity}"


def model(config: str, item: str | None = None) -> str:
    """``/model/<config>`` (one preset's space in the model view) or an item under it."""
    return f"{MODEL}/{config}" if not item else f"{MODEL}/{config}/{item}"

"""Walking limits as the plan carries them (SI, one optional number per check), for the report."""

from __future__ import annotations

from benchrig.plan.steps import Frozen


class WalkingLimits(Frozen):
    """The limits of a configuration's walking checks; None: that check is not asked for."""

    tracking_rms_m: float | None = None
    tracking_max_m: float | None = None
    flatness_rms_m_s: float | None = None
    speed_band: float | None = None
    alignment_min: float | None = None
    no_slip_mu: float | None = None
    drag_force_min_n: float | None = None

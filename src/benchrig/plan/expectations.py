"""Walking limits as the plan carries them (SI, one optional number per check), for the report."""

from __future__ import annotations

from benchrig.plan.steps import Frozen

#: The check (report.json ``name``) each limit is of.
CHECK_OF_LIMIT = {
    "tracking_rms_m": "tracking_rms",
    "tracking_max_m": "tracking_max",
    "flatness_rms_m_s": "stance_flatness",
    "speed_band": "stance_speed",
    "alignment_min": "work_alignment",
    "no_slip_mu": "no_slip",
    "drag_force_min_n": "drag_force",
}


class WalkingLimits(Frozen):
    """The limits of a configuration's walking checks; None: that check is not asked for."""

    tracking_rms_m: float | None = None
    tracking_max_m: float | None = None
    flatness_rms_m_s: float | None = None
    speed_band: float | None = None
    alignment_min: float | None = None
    no_slip_mu: float | None = None
    drag_force_min_n: float | None = None

    def asked(self) -> list[str]:
        """The checks asked for (``work_alignment`` standing for one per motor)."""
        return [CHECK_OF_LIMIT[k] for k, v in self.model_dump().items() if v is not None]

"""Walking expectations of the protocol language: the paper's three dragging criteria, tracking
of the planned foot path, and the drag force (``expectations.walking``, per configuration
``expect_walking``).

Each is judged by the report from the log alone; one left out is not judged. A configuration's
own expectations replace the default's check by check.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from benchrig.protocol.quantities import Length, Ratio, StrictModel, Velocity, Weight


class TrackingLimit(StrictModel):
    """Foot-position error against the planned path over the walk (foot space, like the path
    tolerance of ros2_control's joint_trajectory_controller): its RMS and its largest value."""

    rms: Length | None = Field(None, gt=0.0, description="Largest RMS error, e.g. 3 mm.")
    max: Length | None = Field(None, gt=0.0, description="Largest error anywhere, e.g. 8 mm.")

    @model_validator(mode="after")
    def _one_limit(self) -> TrackingLimit:
        if self.rms is None and self.max is None:
            raise ValueError("give rms, max or both")
        return self


class FlatnessLimit(StrictModel):
    """The stance is flat: RMS of the foot's vertical speed over the stances (y_dot = 0)."""

    rms: Velocity = Field(gt=0.0, description="Largest RMS of y_dot, e.g. 15 mm/s.")


class SpeedLimit(StrictModel):
    """The stance runs at the planned speed: every stance's mean x_dot within a relative band
    (x_dot = constant)."""

    band: Ratio = Field(gt=0.0, le=1.0, description="Largest |mean - planned| / planned.")


class AlignmentLimit(StrictModel):
    """Each motor works for the drag: the fraction of stance time with tau q_dot > 0."""

    min: Ratio = Field(gt=0.0, le=1.0, description="Smallest fraction, e.g. 80 %.")


class NoSlipLimit(StrictModel):
    """The foot grips: |F_x / F_y| of the predicted foot force below mu in the stances, and no
    slip in the log."""

    mu: float = Field(gt=0.0, le=3.0, description="Friction coefficient of the foot.")


class DragLimit(StrictModel):
    """The crane scale's drag force through the stances, at least a minimum."""

    min: Weight = Field(gt=0.0, description="In N, or as a mass on the scale: 5 lb.")


class WalkingExpectations(StrictModel):
    """What a walk must show; checks left out are not judged."""

    tracking: TrackingLimit | None = None
    stance_flatness: FlatnessLimit | None = None
    stance_speed: SpeedLimit | None = None
    work_alignment: AlignmentLimit | None = None
    no_slip: NoSlipLimit | None = None
    drag_force: DragLimit | None = None

    def over(self, default: WalkingExpectations | None) -> WalkingExpectations:
        """These expectations, with the default's for the checks these leave out."""
        if default is None:
            return self
        mine = self.model_dump(exclude_none=True)
        return default.model_copy(update={k: getattr(self, k) for k in mine})

    @property
    def empty(self) -> bool:
        """Nothing to judge."""
        return not self.model_dump(exclude_none=True)

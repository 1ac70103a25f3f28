"""The plan as typed data: the contract between the planner, the runner, the report and the views.

``benchrig.protocol`` resolves a protocol on a rig into a ``Plan``; ``benchrig.runner`` executes
it; the log keeps it as ``plan.json``; ``read_plan`` gives it back to ``benchrig.report`` and
``benchrig.viz``. Imports only ``benchrig.errors`` and ``benchrig.model``.
"""

from benchrig.plan.document import Plan, PlannedConfiguration
from benchrig.plan.expectations import WalkingLimits
from benchrig.plan.reader import (
    MODEL_RECORD,
    PLAN_ATTACHMENT,
    ModelRecord,
    read_model_record,
    read_plan,
)
from benchrig.plan.steps import (
    MOTORS,
    ClampParams,
    ClampStep,
    DurationParams,
    FollowPathParams,
    FollowPathStep,
    HoldStep,
    LoadParams,
    PerMotor,
    PlannedPose,
    PlanStep,
    Point,
    PoseParams,
    PoseStep,
    PromptParams,
    PromptStep,
    RampCurrentParams,
    RampCurrentStep,
    ReleaseStep,
    SampleScaleParams,
    SampleScaleStep,
    SetGeometryParams,
    SetGeometryStep,
    StanceInfo,
    StepHeader,
    WaitStep,
)

__all__ = [
    "MODEL_RECORD",
    "MOTORS",
    "PLAN_ATTACHMENT",
    "ClampParams",
    "ClampStep",
    "DurationParams",
    "FollowPathParams",
    "FollowPathStep",
    "HoldStep",
    "LoadParams",
    "ModelRecord",
    "PerMotor",
    "Plan",
    "PlanStep",
    "PlannedConfiguration",
    "PlannedPose",
    "Point",
    "PoseParams",
    "PoseStep",
    "PromptParams",
    "PromptStep",
    "RampCurrentParams",
    "RampCurrentStep",
    "ReleaseStep",
    "SampleScaleParams",
    "SampleScaleStep",
    "SetGeometryParams",
    "SetGeometryStep",
    "StanceInfo",
    "StepHeader",
    "WaitStep",
    "WalkingLimits",
    "read_model_record",
    "read_plan",
]

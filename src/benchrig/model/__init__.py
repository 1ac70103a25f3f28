"""The five-bar leg model: geometry, kinematics, Jacobian, statics, workspace, stance search,
the sensitivity of a pose and the uncertainty of a prediction.

Pure NumPy and vectorised: every function takes scalars or arrays of any shape. This room imports
nothing of benchrig but ``benchrig.errors``.
"""

from benchrig.errors import GeometryError, UnreachablePose
from benchrig.model.calibration import Calibration, MotorModel
from benchrig.model.jacobian import (
    condition_number,
    determinant,
    inverse,
    is_singular,
    jacobian,
    singular_values,
)
from benchrig.model.kinematics import (
    ASSEMBLY_BRANCHES,
    DEFAULT_MODE,
    WORKING_MODES,
    LegState,
    assembly_branch,
    forward_kinematics,
    inverse_kinematics,
    working_mode,
    wrap_angle,
)
from benchrig.model.lengths import (
    LINK_NAMES,
    PAPER_WORKSPACE_AREAS_M2,
    PRESET_ORDER,
    PRESETS,
    LinkLengths,
    preset,
    resolve_lengths,
)
from benchrig.model.sensitivity import force_gradient, max_fx_at, relative_sensitivity_per_m
from benchrig.model.stance import Stance, best_stance
from benchrig.model.statics import (
    JointForce,
    MaxForce,
    foot_force,
    foot_force_at_joints,
    force_map_matrix,
    fx_without_slip_per_nm,
    joint_torques,
    max_force_per_nm,
)
from benchrig.model.uncertainty import (
    ConfigurationState,
    Measured,
    MotorReading,
    PredictionUncertainties,
    Propagated,
    measurement_uncertainty,
    normalised_error,
    propagate,
    propagate_all,
    ratio_uncertainties,
    state_at_pose,
)
from benchrig.model.workspace import (
    DEFAULT_RESOLUTION_M,
    WorkspaceGrid,
    bounding_box,
    workspace,
    workspace_area,
)

__all__ = [
    "ASSEMBLY_BRANCHES",
    "DEFAULT_MODE",
    "DEFAULT_RESOLUTION_M",
    "LINK_NAMES",
    "PAPER_WORKSPACE_AREAS_M2",
    "PRESETS",
    "PRESET_ORDER",
    "WORKING_MODES",
    "Calibration",
    "ConfigurationState",
    "GeometryError",
    "JointForce",
    "LegState",
    "LinkLengths",
    "MaxForce",
    "Measured",
    "MotorModel",
    "MotorReading",
    "PredictionUncertainties",
    "Propagated",
    "Stance",
    "UnreachablePose",
    "WorkspaceGrid",
    "assembly_branch",
    "best_stance",
    "bounding_box",
    "condition_number",
    "determinant",
    "foot_force",
    "foot_force_at_joints",
    "force_gradient",
    "force_map_matrix",
    "forward_kinematics",
    "fx_without_slip_per_nm",
    "inverse",
    "inverse_kinematics",
    "is_singular",
    "jacobian",
    "joint_torques",
    "max_force_per_nm",
    "max_fx_at",
    "measurement_uncertainty",
    "normalised_error",
    "preset",
    "propagate",
    "propagate_all",
    "ratio_uncertainties",
    "relative_sensitivity_per_m",
    "resolve_lengths",
    "singular_values",
    "state_at_pose",
    "working_mode",
    "workspace",
    "workspace_area",
    "wrap_angle",
]

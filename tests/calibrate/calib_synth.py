"""Synthetic calibration samples through the real model: a bench with known true values, the
foot held at planned poses, the currents stepped, and a scale that adds its noise and rounds to
its display step, as the simulated bench's indicator does (``benchrig.sim.scale_twin``).

The poses are planned with the rig's calibration, so a true offset that differs from the rig's
puts the link elsewhere than planned, as on a real bench: the motors report the shaft angle the
rig commanded, the link sits at the true offset plus that angle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from benchrig.calibrate.parameters import BenchValues
from benchrig.calibrate.samples import LogInfo, SampleGroup, SampleSet
from benchrig.model import (
    Calibration,
    MotorModel,
    foot_force_at_joints,
    inverse_kinematics,
    jacobian,
    max_force_per_nm,
    preset,
)
from benchrig.model.kinematics import assembly_branch
from benchrig.plan import MOTORS, PlanUncertainty

G = 9.80665
RIG_MOTORS = {
    "A": MotorModel(Calibration(np.radians(-90.0), 1), 0.78),
    "D": MotorModel(Calibration(np.radians(-90.0), -1), 0.78),
}
#: The two foot targets of protocols/calibrate.yaml, m.
POSES = ((-0.05, -0.21), (0.13, -0.17))
CONFIGURATIONS = ("baseline", "retracted-BC", "elongated-N")
LEVELS_A = (0.33, 0.67, 1.0)  # protocols/calibrate.yaml's staircase


@dataclass(frozen=True)
class Design:
    """What the synthetic run holds."""

    configurations: Sequence[str] = CONFIGURATIONS
    poses: Sequence[tuple[float, float]] = POSES
    levels_a: Sequence[float] = LEVELS_A
    repeats: int = 3
    samples: int = 3
    noise_n: float = 0.3
    display_step_kg: float = 0.1
    scale_sign: int = -1


def truth(
    kt: float = 0.702, friction: float = 0.05, offset_a_deg: float = 0.5, offset_d_deg: float = 0.0
) -> BenchValues:
    """A bench that differs from the rig: its torque constant, friction and offsets."""
    return BenchValues(
        dict.fromkeys(MOTORS, kt),
        dict.fromkeys(MOTORS, friction),
        {
            "A": Calibration(np.radians(-90.0 + offset_a_deg), 1),
            "D": Calibration(np.radians(-90.0 + offset_d_deg), -1),
        },
    )


def _group(
    config: str,
    foot: tuple[float, float],
    true: BenchValues,
    design: Design,
    rng: np.random.Generator,
) -> SampleGroup:
    lengths = preset(config)
    state = inverse_kinematics(lengths, foot[0], foot[1], "-+")
    signs = design.scale_sign * max_force_per_nm(jacobian(lengths, state)).signs_x
    q_planned = {"A": float(state.q_a), "D": float(state.q_d)}
    position = {m: RIG_MOTORS[m].calibration.motor_position(q_planned[m]) for m in MOTORS}
    q_true = {m: true.calibration[m].link_angle(position[m]) for m in MOTORS}
    n = len(design.levels_a) * design.repeats * design.samples
    levels = np.tile(np.repeat(design.levels_a, design.samples), design.repeats)
    current, tau = {}, {}
    for i, m in enumerate(MOTORS):
        link_sign = float(signs[i])
        current[m] = RIG_MOTORS[m].calibration.to_motor(link_sign * levels)
        t = true.calibration[m].to_link(true.torque_constant_nm_per_a[m] * current[m])
        tau[m] = np.sign(t) * np.maximum(np.abs(t) - true.friction_nm[m], 0.0)
    force = foot_force_at_joints(
        lengths, q_true["A"], q_true["D"], tau["A"], tau["D"], str(assembly_branch(state))
    )
    tension = np.maximum(design.scale_sign * force.fx_n, 0.0)
    noisy_kg = (tension + rng.normal(0.0, design.noise_n, n)) / G
    shown = np.round(noisy_kg / design.display_step_kg) * design.display_step_kg * G
    return SampleGroup(
        log="synthetic",
        configuration=config,
        lengths=lengths,
        branch=str(assembly_branch(state)),  # type: ignore[arg-type]
        position_rad={m: np.full(n, position[m]) for m in MOTORS},
        current_a=current,
        measured_n=shown,
        repeat=np.repeat(np.arange(design.repeats), len(design.levels_a) * design.samples),
    )


def _joined(parts: list[SampleGroup]) -> SampleGroup:
    """The poses of one configuration as one group (as the log's gather makes them)."""
    first = parts[0]
    return SampleGroup(
        log=first.log,
        configuration=first.configuration,
        lengths=first.lengths,
        branch=first.branch,
        position_rad={m: np.concatenate([p.position_rad[m] for p in parts]) for m in MOTORS},
        current_a={m: np.concatenate([p.current_a[m] for p in parts]) for m in MOTORS},
        measured_n=np.concatenate([p.measured_n for p in parts]),
        repeat=np.concatenate([p.repeat for p in parts]),
    )


def samples(true: BenchValues, seed: int, design: Design = Design()) -> SampleSet:
    """One synthetic calibration run of ``design`` on a bench with the values ``true``."""
    rng = np.random.default_rng(seed)
    groups = tuple(
        _joined([_group(c, foot, true, design, rng) for foot in design.poses])
        for c in design.configurations
    )
    budget = PlanUncertainty(
        scale_noise_n=design.noise_n, scale_display_step_n=design.display_step_kg * G
    )
    info = LogInfo("synthetic", "0" * 64, "0" * 64, None)
    return SampleSet(groups, (info,), dict(RIG_MOTORS), budget, design.scale_sign)

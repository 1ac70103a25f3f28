"""Several legs at once: a gait (every leg on the walk's path, each a share of a cycle later
than the one before, its swing leaving and meeting the floor at the stance's speed, since the
legs share one floor) and the hold through a morph (every motor alive, each leg at the pose the
planner found usable all through the change).

Each leg plans its own moves in its own joints (A and D) with the executor's one-leg tools; the
streamer sends them together through ``LegPrograms`` under the rig's motor names (``left.A``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from benchrig.errors import FaultError
from benchrig.model.legs import joint_map
from benchrig.model.paths import JointPath, path_window, walk_cycle
from benchrig.plan import FollowPathParams, FollowPathStep
from benchrig.protocol.estimate import POSE_SETTLE_S
from benchrig.runner.programs import HoldPosition, LegPrograms, Program, TrackPath

if TYPE_CHECKING:
    from benchrig.runner.executor import StepExecutor

#: Rate at which a gait's paths are sampled (as the executor's one-leg paths).
GAIT_PATH_RATE_HZ = 200.0
#: Foot speed of each leg's approach to its start on the gait's path (m/s).
GAIT_APPROACH_SPEED_M_S = 0.1


def _track_legs(ex: StepExecutor, paths: Mapping[str, JointPath], kind: str = "track") -> None:
    """Track every leg's path together (pose gains), then hold where they end."""
    programs: dict[str, Program] = {}
    for leg, path in paths.items():
        kp, kd = ex.gains("pose", leg)
        calibration = {m: ex.motors[name].calibration for m, name in joint_map(leg).items()}
        programs[leg] = TrackPath(path, calibration, kp, kd, kind=kind)
    ex.streamer.set_program(LegPrograms(programs))
    ex.streamer.wait_program_done(POSE_SETTLE_S)
    ex.held_motor_position = _ends(ex, paths)


def _ends(ex: StepExecutor, paths: Mapping[str, JointPath]) -> dict[str, float]:
    """Each motor's shaft angle at the end of its leg's path."""
    out = {}
    for leg, path in paths.items():
        names = joint_map(leg)
        for joint, q in (("A", path.q_a), ("D", path.q_d)):
            out[names[joint]] = ex.motors[names[joint]].calibration.motor_position(float(q[-1]))
    return out


def _hold_all(ex: StepExecutor, which: str = "pose", ceiling: bool = False) -> None:
    """Every motor holds its last planned angle (pose or walk gains, the walk's ceiling)."""
    programs: dict[str, Program] = {}
    for leg in ex.legs:
        kp, kd = ex.gains("walk" if which == "walk" else "pose", leg)
        held = {m: ex.held_motor_position[name] for m, name in joint_map(leg).items()}
        programs[leg] = HoldPosition(
            held, kp, kd, ceiling=ex.walk_ceiling(leg) if ceiling else None
        )
    ex.streamer.set_program(LegPrograms(programs))


def hold_through_morph(ex: StepExecutor, hold_link_rad: Mapping[str, float]) -> None:
    """Bring every leg to its morph pose (a joint-space move) and hold it there, so the links
    can change length under motors that stay alive."""
    paths = {}
    for leg in ex.legs:
        goal = {joint: hold_link_rad[name] for joint, name in joint_map(leg).items()}
        paths[leg] = ex.joint_move(goal, leg)
    _track_legs(ex, paths)
    _hold_all(ex)
    ex.pose = None


def _leg_paths(ex: StepExecutor, step: FollowPathStep) -> dict[str, JointPath]:
    """Each leg's window of the walk: ``cycles`` cycles from its phase, unwrapped to its turn."""
    p = step.params
    assert p.phases is not None
    walk = walk_cycle(
        ex.lengths,
        p.stance_start_m,
        p.stance_end_m,
        p.stance_duration_s,
        p.swing_duration_s,
        p.swing_height_m,
        p.cycles + 1,
        GAIT_PATH_RATE_HZ,
        p.mode,
        match_ground=True,  # the legs share one floor: no scuff at touchdown
    )
    if not walk.feasible:
        raise FaultError("the gait's path is not feasible in the present geometry")
    period = p.stance_duration_s + p.swing_duration_s
    return {
        leg: path_window(walk, phase * period, p.cycles * period) for leg, phase in p.phases.items()
    }


def walk_gait(ex: StepExecutor, step: FollowPathStep) -> str:
    """Every leg to its start on the gait's path, then the walk (commands of kind ``walk``,
    within each motor's walk ceiling); with a load the body is lowered onto the carriages
    first and lifted off after, and the scale is read all along."""
    p = step.params
    paths = _leg_paths(ex, step)
    approach = {
        leg: ex._approach(
            (float(path.foot_m[0, 0]), float(path.foot_m[0, 1])),
            p.mode,
            GAIT_APPROACH_SPEED_M_S,
            leg,
        )
        for leg, path in paths.items()
    }
    _track_legs(ex, approach)
    for leg, path in paths.items():
        q_now = ex.measured_link_angles(leg)
        paths[leg] = dataclasses.replace(
            path, q_a=unwrap_to(path.q_a, q_now["A"]), q_d=unwrap_to(path.q_d, q_now["D"])
        )
        ex._check_windows(paths[leg], leg)
    if p.load is not None:
        _hold_all(ex, "walk", ceiling=True)  # stiff before the body's weight comes on the feet
        ex.prompt(step, p.load.setup_prompt, ground_action(step.params))
    _walk_legs(ex, paths, read_scale=p.load is not None)
    if p.load is not None:
        ex.prompt(step, p.load.teardown_prompt, "clear_ground")
    ex.pose = p.start_pose
    return f"{p.cycles} cycles, {len(paths)} legs"


def _walk_legs(ex: StepExecutor, paths: Mapping[str, JointPath], read_scale: bool) -> None:
    programs: dict[str, Program] = {}
    for leg, path in paths.items():
        kp, kd = ex.gains("walk", leg)
        calibration = {m: ex.motors[name].calibration for m, name in joint_map(leg).items()}
        programs[leg] = TrackPath(
            path, calibration, kp, kd, kind="walk", ceiling=ex.walk_ceiling(leg)
        )
    ex.follow_walk(LegPrograms(programs), read_scale)
    ex.held_motor_position = _ends(ex, paths)


def ground_action(params: FollowPathParams) -> str:
    """The operator action that puts the foot on the carriage at the stance line with the load."""
    load = params.load
    assert load is not None
    return (
        f"set_ground y={params.stance_start_m[1]:.6f} mass_kg={load.mass_kg:.6g} "
        f"static_friction={load.static_friction:.6g} kinetic_friction={load.kinetic_friction:.6g}"
    )


def unwrap_to(q: np.ndarray, reference: float) -> np.ndarray:
    """``q`` made continuous and shifted by whole turns so its first sample is nearest
    ``reference``."""
    q = np.unwrap(q)
    shifted: np.ndarray = q + 2.0 * np.pi * np.round((reference - q[0]) / (2.0 * np.pi))
    return shifted

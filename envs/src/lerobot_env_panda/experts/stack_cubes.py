"""Scripted expert for ``StackCubes-v0``: top grasp of the red cube, place it on the green one."""

from __future__ import annotations

import numpy as np

from lerobot_env_panda.experts.base import Phase, Pose, hold, nearest_yaw
from lerobot_env_panda.tasks.base import quat_yaw
from lerobot_env_panda.tasks.stack_cubes import BASE_HALF, PICK_HALF

CARRY_Z = 0.16  # grip-site height while carrying (cube bottom ~ 12 cm above the table)


def _above_pick(state: dict[str, np.ndarray], start: Pose) -> Pose:
    yaw = nearest_yaw(quat_yaw(state["pick_quat"]), start.yaw, np.pi / 2)
    return Pose(state["pick_pos"] + [0.0, 0.0, 0.10], yaw)


def _at_pick(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return Pose(state["pick_pos"] + [0.0, 0.0, 0.002], start.yaw)


def _lift(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return Pose(np.array([*start.pos[:2], CARRY_Z]), start.yaw)


def _in_hand_offset(state: dict[str, np.ndarray]) -> np.ndarray:
    """Where the cube sits relative to the grip site (corrects for slip in the grasp)."""
    return state["pick_pos"] - state["grip_pos"]


def _above_base(state: dict[str, np.ndarray], start: Pose) -> Pose:
    offset = _in_hand_offset(state)
    yaw = nearest_yaw(quat_yaw(state["base_quat"]), start.yaw, np.pi / 2)
    return Pose(np.array([*(state["base_pos"][:2] - offset[:2]), CARRY_Z]), yaw)


def _onto_base(state: dict[str, np.ndarray], start: Pose) -> Pose:
    offset = _in_hand_offset(state)
    cube_z = state["base_pos"][2] + BASE_HALF + PICK_HALF + 0.004
    return Pose(np.array([*(state["base_pos"][:2] - offset[:2]), cube_z - offset[2]]), start.yaw)


def _retreat(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return start.moved(dz=0.08)


def stack_cubes_phases() -> list[Phase]:
    """The waypoint table (about 135 control steps, 6.8 s at 20 Hz)."""
    return [
        Phase("approach", 25, _above_pick, gripper=1.0),
        Phase("descend", 15, _at_pick, gripper=1.0),
        Phase("settle", 5, hold, gripper=1.0),
        Phase("close", 8, hold, gripper=0.0),
        Phase("lift", 15, _lift, gripper=0.0),
        Phase("carry", 22, _above_base, gripper=0.0),
        Phase("lower", 15, _onto_base, gripper=0.0),
        Phase("settle_place", 5, hold, gripper=0.0),
        Phase("release", 6, hold, gripper=1.0),
        Phase("retreat", 12, _retreat, gripper=1.0),
    ]

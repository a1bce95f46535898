"""Scripted expert for ``BoxLid-v0``: pinch the handle tab from above, swing it down on the hinge arc.

The fingers pinch the tab along the hinge axis, so the tab pivots between them while the
grip site follows the circle about the hinge; the gripper stays vertical all the way (turning
it with the lid drives the arm into joint limits).
"""

from __future__ import annotations

import numpy as np

from lerobot_env_panda.experts.base import Path, Phase, Pose, hold, nearest_yaw
from lerobot_env_panda.tasks.box_lid import lid_rotation

GRIP_ALONG_TAB = 0.005  # grip point: this far from the tab centre towards its free end


def _grip_point(state: dict[str, np.ndarray]) -> np.ndarray:
    return state["tab_pos"] + GRIP_ALONG_TAB * state["tab_up"]


def _above_tab(state: dict[str, np.ndarray], start: Pose) -> Pose:
    yaw = nearest_yaw(float(state["box_yaw"]), start.yaw, np.pi)
    return Pose(_grip_point(state) + [0.0, 0.0, 0.08], yaw)


def _at_tab(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return Pose(_grip_point(state), start.yaw)


def _swing_closed(state: dict[str, np.ndarray], start: Pose) -> Path:
    """Circle about the hinge, from the current lid angle to closed, through the grasped point."""
    hinge, box_rot = state["hinge_pos"], state["box_rot"]
    radius_box = box_rot.T @ (state["grip_pos"] - hinge)
    swing = -float(state["lid_angle"])

    def path(s: float) -> Pose:
        return Pose(hinge + box_rot @ lid_rotation(s * swing) @ radius_box, start.yaw)

    return path


def _retreat(state: dict[str, np.ndarray], start: Pose) -> Pose:
    return start.moved(dz=0.08)


def box_lid_phases() -> list[Phase]:
    """The waypoint table (about 120 control steps, 6 s at 20 Hz)."""
    return [
        Phase("approach", 25, _above_tab, gripper=1.0),
        Phase("descend", 15, _at_tab, gripper=1.0),
        Phase("settle", 5, hold, gripper=1.0),
        Phase("close", 8, hold, gripper=0.0),
        Phase("swing", 40, _swing_closed, gripper=0.0),
        Phase("settle_closed", 5, hold, gripper=0.0),
        Phase("release", 6, hold, gripper=1.0),
        Phase("retreat", 12, _retreat, gripper=1.0),
    ]

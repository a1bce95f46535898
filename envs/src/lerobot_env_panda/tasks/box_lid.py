"""``BoxLid-v0``: grasp the handle of the open lid of a wooden box and close the lid.

The box (14 x 18 x 8 cm, fixed to the table) stands with its opening towards the robot, at a
random position (x in [0.42, 0.52] m, y in [-0.08, 0.08] m: a 10 x 16 cm region, the size 30
demonstrations cover) and a random yaw in [-0.3, 0.3] rad. Its lid is hinged along the far top edge
(damping 0.05, friction loss 0.12: it stays where it is left) and starts open at a random angle
in [1.4, 1.6] rad (about upright). A 4 x 3 x 1.2 cm handle tab sticks out of the lid's free
edge; it is 3 cm wide along the hinge axis, so a vertical gripper pinching it lets it pivot
between the fingers while the lid turns.

Subtasks:

- ``lid_grasped``: both fingers touch the lid (the tab).
- ``lid_closed``: the hinge angle is below ``CLOSED_ANGLE`` (0.08 rad, 4.6 deg).

``environment_state`` (8): box x, y (2, m; centre of its base), box yaw as sin and cos (2),
hinge angle (1, rad, 0 = closed), handle tab centre position (3, m). With ``object_offsets`` (11):
then the tab's offset from the grip site (3, m).
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_env_panda.tasks.base import Task, yaw_quat

LENGTH, WIDTH, HEIGHT, WALL = 0.14, 0.18, 0.08, 0.01  # box outer size (x along the lid), metres
LID_T = 0.01
TAB = (0.02, 0.015, 0.006)  # half sizes: along the lid, along the hinge, across
CLOSED_ANGLE = 0.08
OPEN_RANGE = (1.4, 1.6)
HINGE_LOCAL = np.array([LENGTH / 2 + 0.001, 0.0, HEIGHT])  # hinge axis point, box frame
TAB_LOCAL = np.array([-(LENGTH + 0.002) - TAB[0], 0.0, LID_T / 2])  # tab centre, lid frame

_L, _W, _H = LENGTH / 2, WIDTH / 2, HEIGHT / 2
_OBJECTS = f"""
<body name="box" pos="0.5 0 0">
  <geom name="box_bottom" class="object" type="box" material="wood" size="{_L} {_W} {WALL / 2}"
        pos="0 0 {WALL / 2}"/>
  <geom name="box_front" class="object" type="box" material="wood" size="{WALL / 2} {_W} {_H}"
        pos="{-_L + WALL / 2} 0 {_H}"/>
  <geom name="box_back" class="object" type="box" material="wood" size="{WALL / 2} {_W} {_H}"
        pos="{_L - WALL / 2} 0 {_H}"/>
  <geom name="box_left" class="object" type="box" material="wood" size="{_L - WALL} {WALL / 2} {_H}"
        pos="0 {_W - WALL / 2} {_H}"/>
  <geom name="box_right" class="object" type="box" material="wood" size="{_L - WALL} {WALL / 2} {_H}"
        pos="0 {-_W + WALL / 2} {_H}"/>
  <body name="lid" pos="{HINGE_LOCAL[0]} 0 {HEIGHT}">
    <joint name="lid_hinge" type="hinge" axis="0 1 0" range="-0.02 1.75" damping="0.05"
           frictionloss="0.12" armature="0.001"/>
    <geom name="lid" class="object" type="box" material="wood_dark" mass="0.1"
          size="{(LENGTH + 0.002) / 2} {_W} {LID_T / 2}" pos="{-(LENGTH + 0.002) / 2} 0 {LID_T / 2}"/>
    <geom name="lid_tab" class="object" type="box" rgba="0.75 0.2 0.15 1" mass="0.01"
          size="{TAB[0]} {TAB[1]} {TAB[2]}" pos="{TAB_LOCAL[0]} 0 {TAB_LOCAL[2]}"/>
  </body>
</body>
"""


def lid_rotation(angle: float) -> np.ndarray:
    """Rotation of the lid frame relative to the box frame at hinge ``angle`` (about +y)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class BoxLid(Task):
    name = "BoxLid-v0"
    instruction = "Grasp the handle of the box lid and close the lid."
    subtasks = ("lid_grasped", "lid_closed")
    env_state_names = (
        "box_pos_x",
        "box_pos_y",
        "box_yaw_sin",
        "box_yaw_cos",
        "lid_angle",
        *(f"tab_pos_{a}" for a in "xyz"),
    )
    offset_names = tuple(f"tab_from_grip_{a}" for a in "xyz")  # the goal is an angle: ``lid_angle``

    def objects_xml(self) -> str:
        return _OBJECTS

    def bind(self, model: mujoco.MjModel) -> None:
        super().bind(model)
        self._box = model.body("box").id
        self._lid = model.body("lid").id
        self._tab = model.geom("lid_tab").id
        self._hinge_q = model.joint("lid_hinge").qposadr[0]
        self._yaw = 0.0

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        x, y = rng.uniform(0.42, 0.52), rng.uniform(-0.08, 0.08)
        self._yaw = float(rng.uniform(-0.3, 0.3))
        model.body_pos[self._box] = [x, y, 0.0]
        model.body_quat[self._box] = yaw_quat(self._yaw)
        data.qpos[self._hinge_q] = rng.uniform(*OPEN_RANGE)

    def lid_angle(self, data: mujoco.MjData) -> float:
        return float(data.qpos[self._hinge_q])

    def evaluate(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, bool]:
        left, right = self.fingers_touching(data, {self._lid})
        return {"lid_grasped": left and right, "lid_closed": self.lid_angle(data) < CLOSED_ANGLE}

    def environment_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        return np.concatenate(
            [
                data.xpos[self._box][:2],
                [np.sin(self._yaw), np.cos(self._yaw), self.lid_angle(data)],
                data.geom_xpos[self._tab],
            ]
        )

    def offsets(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        return self.from_grip(data, data.geom_xpos[self._tab])

    def privileged_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        box_rot = data.xmat[self._box].reshape(3, 3)
        return {
            "box_pos": data.xpos[self._box].copy(),
            "box_rot": box_rot.copy(),
            "box_yaw": np.array(self._yaw),
            "hinge_pos": data.xpos[self._lid].copy(),
            "lid_angle": np.array(self.lid_angle(data)),
            "tab_pos": data.geom_xpos[self._tab].copy(),
            "tab_up": box_rot @ lid_rotation(self.lid_angle(data)) @ np.array([-1.0, 0.0, 0.0]),
        }

"""``StackCubes-v0``: pick the red cube and stack it on the green one.

Objects: a red 4 cm cube (100 g) and a green 5 cm cube (200 g), both free bodies. The red cube's
centre is uniform in a 14 x 14 cm square left of the robot (``PICK_REGION``), the green one's in
the mirrored square on the right (``BASE_REGION``), each with a random yaw in [-15, 15] deg.
Regions of this size are what ACT's simulated tasks use; they are what 30 demonstrations cover
(with the whole 24 x 44 cm workspace and +-45 deg, policies trained on 30 demos grasped in 100%
of the training layouts but 35% of new ones).

Subtasks (judged from the simulator state):

- ``cube_grasped``: both fingers touch the red cube and it is lifted 1 cm off the table.
- ``cube_stacked``: the red cube rests on the green one (centres within 1.5 cm horizontally,
  bottom face on the top face within 1 cm), neither finger touches it, and both cubes have
  been still (< 2 cm/s) for ``STABLE_STEPS`` consecutive control steps.

``environment_state`` (7): red cube position (3, m) and yaw (1, rad, modulo the cube's 90 deg
symmetry), green cube x, y (2, m) and yaw (1). With ``object_offsets`` (13): then the red cube's
offset from the grip site (3, m) and from where it rests when stacked (3, m: centred on the green
cube's top face).
Only quantities that vary are observed: a resting object's height or tilt is constant up to
contact jitter, so its std in the dataset stats is ~1e-8 and mean/std normalization would turn a
0.1 mm settle at evaluation into a value of thousands (an earlier layout had the green cube's
height in it: std 1.2e-8 over 30 demos, 0.1 mm lower after the first step at evaluation).
"""

from __future__ import annotations

import mujoco
import numpy as np

from lerobot_env_panda.tasks.base import Task, symmetric_yaw, yaw_quat

PICK_HALF = 0.02
BASE_HALF = 0.025
PICK_REGION = ((0.43, 0.57), (0.05, 0.19))  # x and y ranges (m) of the red cube's centre
BASE_REGION = ((0.43, 0.57), (-0.19, -0.05))  # of the green cube's: always >= 10 cm from the red one
MAX_YAW = np.pi / 12
STABLE_STEPS = 5  # 0.25 s at 20 Hz
STILL_SPEED = 0.02  # m/s

_OBJECTS = f"""
<body name="cube_pick" pos="0.5 0.1 {PICK_HALF}">
  <freejoint name="cube_pick"/>
  <geom name="cube_pick" class="object" type="box" size="{PICK_HALF} {PICK_HALF} {PICK_HALF}"
        mass="0.1" rgba="0.85 0.15 0.15 1"/>
</body>
<body name="cube_base" pos="0.5 -0.1 {BASE_HALF}">
  <freejoint name="cube_base"/>
  <geom name="cube_base" class="object" type="box" size="{BASE_HALF} {BASE_HALF} {BASE_HALF}"
        mass="0.2" rgba="0.2 0.65 0.25 1"/>
</body>
"""


class StackCubes(Task):
    name = "StackCubes-v0"
    instruction = "Pick up the red cube and stack it on top of the green cube."
    subtasks = ("cube_grasped", "cube_stacked")
    env_state_names = (
        *(f"red_cube_pos_{a}" for a in "xyz"),
        "red_cube_yaw",
        "green_cube_pos_x",
        "green_cube_pos_y",
        "green_cube_yaw",
    )
    offset_names = (*(f"red_cube_from_grip_{a}" for a in "xyz"), *(f"red_cube_from_stacked_{a}" for a in "xyz"))

    def objects_xml(self) -> str:
        return _OBJECTS

    def bind(self, model: mujoco.MjModel) -> None:
        super().bind(model)
        self._pick = model.body("cube_pick").id
        self._base = model.body("cube_base").id
        self._pick_q = model.joint("cube_pick").qposadr[0]
        self._base_q = model.joint("cube_base").qposadr[0]
        self._pick_v = model.joint("cube_pick").dofadr[0]
        self._base_v = model.joint("cube_base").dofadr[0]
        self._still_steps = 0

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        pick_xy = [rng.uniform(*PICK_REGION[0]), rng.uniform(*PICK_REGION[1])]
        base_xy = [rng.uniform(*BASE_REGION[0]), rng.uniform(*BASE_REGION[1])]
        pick_yaw, base_yaw = rng.uniform(-MAX_YAW, MAX_YAW, size=2)
        data.qpos[self._pick_q : self._pick_q + 7] = [*pick_xy, PICK_HALF, *yaw_quat(pick_yaw)]
        data.qpos[self._base_q : self._base_q + 7] = [*base_xy, BASE_HALF, *yaw_quat(base_yaw)]
        self._still_steps = 0

    def is_on_top(self, data: mujoco.MjData) -> bool:
        """The red cube's bottom face lies on the green cube's top face, centred within 1.5 cm."""
        pick, base = data.xpos[self._pick], data.xpos[self._base]
        centred = np.linalg.norm(pick[:2] - base[:2]) < 0.015
        resting = abs(pick[2] - PICK_HALF - (base[2] + BASE_HALF)) < 0.01
        return bool(centred and resting)

    def evaluate(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, bool]:
        left, right = self.fingers_touching(data, {self._pick})
        lifted = data.xpos[self._pick][2] > PICK_HALF + 0.01
        speeds = [
            np.linalg.norm(data.qvel[self._pick_v : self._pick_v + 3]),
            np.linalg.norm(data.qvel[self._base_v : self._base_v + 3]),
        ]
        settled = self.is_on_top(data) and not (left or right) and max(speeds) < STILL_SPEED
        self._still_steps = self._still_steps + 1 if settled else 0
        return {
            "cube_grasped": bool(left and right and lifted),
            "cube_stacked": self._still_steps >= STABLE_STEPS,
        }

    def environment_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        pick, base = data.qpos[self._pick_q : self._pick_q + 7], data.qpos[self._base_q : self._base_q + 7]
        yaws = [symmetric_yaw(q, np.pi / 2) for q in (pick[3:], base[3:])]
        return np.array([*pick[:3], yaws[0], *base[:2], yaws[1]])

    def offsets(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        pick, base = data.xpos[self._pick], data.xpos[self._base]
        return np.concatenate([self.from_grip(data, pick), pick - (base + [0.0, 0.0, BASE_HALF + PICK_HALF])])

    def privileged_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        return {
            "pick_pos": data.xpos[self._pick].copy(),
            "pick_quat": data.xquat[self._pick].copy(),
            "base_pos": data.xpos[self._base].copy(),
            "base_quat": data.xquat[self._base].copy(),
        }

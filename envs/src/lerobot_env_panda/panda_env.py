"""``PandaEnv``: a Franka Panda on a table, one task, the Gymnasium and LeRobot env contract.

## Action space (``action_type``)

``"joint_pos"`` (default, the paper's): ``Box(low, high, (8,), float32)``, absolute targets for
the joint position actuators; the bounds are the arm joint ranges and [0, 1] for the gripper.

| Index | Meaning                                   | Unit        | MJCF name                     |
|-------|-------------------------------------------|-------------|-------------------------------|
| 0-6   | arm joint position targets 1..7           | rad         | ``robot:panda0_joint1..7``    |
| 7     | gripper command, 0 = closed, 1 = open     | [0, 1]      | both finger actuators         |

Arm targets outside the joint ranges are clipped to them (the stock actuator ranges are wider
than the joint ranges) and the gripper command is clipped to [0, 1]; each finger actuator gets
``0.04 * g`` metres.

``"grip_pose"``: ``Box(low, high, (5,), float32)``, the grip site's target pose with the fingers
pointing down, solved to arm joint targets by damped least-squares IK (``ArmIK``, warm-started at
the previous step's solution, as the scripted experts do):

| Index | Meaning                                   | Unit        | Bounds                        |
|-------|-------------------------------------------|-------------|-------------------------------|
| 0-2   | grip site position x, y, z (world frame)  | m           | x, y in [-1, 1], z in [0, 1]  |
| 3     | yaw of the fingers about world z          | rad         | [-2 pi, 2 pi]                 |
| 4     | gripper command, 0 = closed, 1 = open     | [0, 1]      |                               |

Both: a non-finite action or one of the wrong shape raises ``ValueError``; an action outside the
space's bounds is accepted and clipped.

## Observation space (``obs_type``)

| Key                       | ``obs_type`` with it                 | Shape / dtype           |
|---------------------------|--------------------------------------|-------------------------|
| ``agent_pos``             | all                                  | (8,) float32            |
| ``environment_state``     | ``state``, ``pixels_state``          | (task dim,) float32     |
| ``pixels/<camera>``       | ``pixels_agent_pos``, ``pixels_state``| (H, W, 3) uint8         |

``agent_pos`` = the 7 arm joint positions (rad) and the gripper opening (0 = closed, 1 = fully
open, 8 cm). ``environment_state`` is documented by each task's ``env_state_names``, and with
``object_offsets`` by its ``offset_names`` after them, and with ``fine_offsets`` by ``fine_<offset name>``
after those (with ``sort_distractors``: ``sorted_env_state_names`` in place of ``env_state_names``);
``Task.state_names`` gives the whole layout.

## Parameters

| Parameter            | Type            | Default               | Description                                    |
|----------------------|-----------------|-----------------------|------------------------------------------------|
| task                 | str             | ``"StackCubes-v0"``   | one of ``TASKS``                               |
| obs_type             | str             | ``"pixels_agent_pos"``| one of ``OBS_TYPES``                           |
| render_mode          | str or None     | ``"rgb_array"``       | ``render()`` returns the cameras side by side |
| observation_width    | int             | 128                   | camera image width (pixels)                    |
| observation_height   | int             | 128                   | camera image height (pixels)                   |
| cameras              | tuple[str, ...] | ``("top", "front")``  | cameras in ``pixels`` (subset of ``CAMERAS``)  |
| object_offsets       | bool            | ``False``             | append the offsets to ``environment_state`` (*) |
| fine_offsets         | bool            | ``False``             | also append them magnified near zero (***)     |
| sort_distractors     | bool            | ``False``             | list the distractors by position, not colour (**) |
| action_type          | str             | ``"joint_pos"``       | one of ``ACTION_TYPES`` (action space above)   |

(*) the moved object's offsets from the grip site and from its goal, ``offset_names`` of the task.
(**) RingInsertion's green and blue rings and stands, each pair by x (``distractor_groups`` of the
task); the other tasks have no distractors, so it changes nothing there.
(***) ``tanh(offset / FINE_OFFSET_SCALE)`` (1 cm) per entry; needs ``object_offsets``.

The control rate is ``CONTROL_HZ`` (20 Hz: 25 physics steps of 2 ms), also in
``metadata["render_fps"]``. Rendering has shadows and reflections off (5x faster on a CPU) and the
OpenGL context is created on the first render, so forkserver vector envs can build the env.
"""

from __future__ import annotations

import logging
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from lerobot_env_panda.kinematics import ArmIK, down_rotation
from lerobot_env_panda.scene import ARM_JOINTS, CAMERAS, FINGER_JOINTS, FINGER_MAX, GRIP_SITE, build_model
from lerobot_env_panda.tasks import TASKS, Task, make_task
from lerobot_env_panda.tasks.base import FINE_OFFSET_SCALE

logger = logging.getLogger(__name__)

OBS_TYPES = ("pixels_agent_pos", "state", "pixels_state")
CONTROL_HZ = 20
PHYSICS_STEPS_PER_CONTROL = 25  # x 2 ms timestep = 50 ms
HOME_QPOS = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 0.0, 0.0])  # hand above the table, fingers down
JOINT_NAMES = tuple(name.removeprefix("robot:panda0_") for name in ARM_JOINTS)
# The action's entries per action type; its length and the recorder's feature names follow from them.
ACTION_NAMES = {
    "joint_pos": (*JOINT_NAMES, "gripper_command"),
    "grip_pose": ("grip_x", "grip_y", "grip_z", "grip_yaw", "gripper_command"),
}
ACTION_TYPES = tuple(ACTION_NAMES)
ACTION_DIMS = {name: len(entries) for name, entries in ACTION_NAMES.items()}
ACTION_DIM = ACTION_DIMS["joint_pos"]
_GRIP_POSE_LOW = np.array([-1.0, -1.0, 0.0, -2 * np.pi, 0.0], dtype=np.float32)
_GRIP_POSE_HIGH = np.array([1.0, 1.0, 1.0, 2 * np.pi, 1.0], dtype=np.float32)


class PandaEnv(gym.Env):
    """A Franka Panda table-top task (see the module docstring for spaces and parameters)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(
        self,
        task: str = "StackCubes-v0",
        obs_type: str = "pixels_agent_pos",
        render_mode: str | None = "rgb_array",
        observation_width: int = 128,
        observation_height: int = 128,
        cameras: tuple[str, ...] = CAMERAS,
        object_offsets: bool = False,
        action_type: str = "joint_pos",
        sort_distractors: bool = False,
        fine_offsets: bool = False,
    ) -> None:
        if obs_type not in OBS_TYPES:
            raise ValueError(f"`obs_type` {obs_type!r} is unknown; choose one of {OBS_TYPES}")
        if action_type not in ACTION_TYPES:
            raise ValueError(f"`action_type` {action_type!r} is unknown; choose one of {ACTION_TYPES}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"`render_mode` {render_mode!r} is not supported; use 'rgb_array' or None")
        unknown = [cam for cam in cameras if cam not in CAMERAS]
        if unknown or not cameras:
            raise ValueError(f"`cameras` {tuple(cameras)} must be a non-empty subset of {CAMERAS}")
        if observation_width < 8 or observation_height < 8:
            raise ValueError(
                f"`observation_width`x`observation_height` ({observation_width}x{observation_height}) "
                "must be at least 8x8"
            )
        self._task = make_task(task)
        self._task.state_names(object_offsets, sort_distractors, fine_offsets)  # refuses fine without offsets
        self.task = task
        self.task_description = self._task.instruction
        self.obs_type = obs_type
        self.object_offsets = object_offsets
        self.sort_distractors = sort_distractors
        self.fine_offsets = fine_offsets
        self.action_type = action_type
        self.render_mode = render_mode
        self.cameras = tuple(cameras)
        self.observation_width = observation_width
        self.observation_height = observation_height

        self.model = build_model(self._task.objects_xml())
        self.data = mujoco.MjData(self.model)
        self._task.bind(self.model)
        self._arm_qpos = np.array([self.model.joint(name).qposadr[0] for name in ARM_JOINTS])
        self._finger_qpos = np.array([self.model.joint(name).qposadr[0] for name in FINGER_JOINTS])
        self.joint_limits = np.array([self.model.joint(name).range for name in ARM_JOINTS])
        self._renderer: mujoco.Renderer | None = None
        self._frames: dict[str, np.ndarray] = {}
        self._achieved = dict.fromkeys(self._task.subtasks, False)

        if action_type == "grip_pose":
            self._ik = ArmIK(self.model, rest_qpos=HOME_QPOS)
            self._ik_q = HOME_QPOS.copy()
            self.action_space = gym.spaces.Box(_GRIP_POSE_LOW, _GRIP_POSE_HIGH, dtype=np.float32)
        else:
            low = np.append(self.joint_limits[:, 0], 0.0).astype(np.float32)
            high = np.append(self.joint_limits[:, 1], 1.0).astype(np.float32)
            self.action_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.observation_space = self._make_observation_space()

    # ----------------------------------------------------------------------------- spaces
    def _make_observation_space(self) -> gym.spaces.Dict:
        spaces: dict[str, gym.Space] = {
            "agent_pos": gym.spaces.Box(-np.inf, np.inf, shape=(8,), dtype=np.float32),
        }
        if self.obs_type in ("state", "pixels_state"):
            dim = len(self._task.state_names(self.object_offsets, fine_offsets=self.fine_offsets))
            spaces["environment_state"] = gym.spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        if self.obs_type in ("pixels_agent_pos", "pixels_state"):
            shape = (self.observation_height, self.observation_width, 3)
            spaces["pixels"] = gym.spaces.Dict(
                {cam: gym.spaces.Box(0, 255, shape=shape, dtype=np.uint8) for cam in self.cameras}
            )
        return gym.spaces.Dict(spaces)

    # ----------------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._arm_qpos] = HOME_QPOS
        self.data.qpos[self._finger_qpos] = FINGER_MAX
        self.data.ctrl[:7] = HOME_QPOS
        self.data.ctrl[7:9] = FINGER_MAX
        self._task.randomize(self.model, self.data, self.np_random)
        mujoco.mj_forward(self.model, self.data)
        self._achieved = dict.fromkeys(self._task.subtasks, False)
        if self.action_type == "grip_pose":
            self._ik_q = HOME_QPOS.copy()
        return self._observation(), self._info(self._update_subtasks())

    def step(self, action: np.ndarray):
        action = np.asarray(action, dtype=np.float64)
        dim = ACTION_DIMS[self.action_type]
        if action.shape != (dim,):
            raise ValueError(
                f"Action dimension mismatch. Expected ({dim},), found {action.shape} (action_type {self.action_type!r})"
            )
        if not np.all(np.isfinite(action)):
            raise ValueError(f"`action` must be finite, found {action.tolist()}")
        self.data.ctrl[:7] = np.clip(self._arm_targets(action), self.joint_limits[:, 0], self.joint_limits[:, 1])
        self.data.ctrl[7:9] = FINGER_MAX * np.clip(action[-1], 0.0, 1.0)
        mujoco.mj_step(self.model, self.data, nstep=PHYSICS_STEPS_PER_CONTROL)
        success = self._update_subtasks()
        reward = float(sum(self._achieved.values()))
        return self._observation(), reward, success, False, self._info(success)

    def _arm_targets(self, action: np.ndarray) -> np.ndarray:
        """The 7 arm joint targets an action asks for (solved from the grip pose with ``grip_pose``)."""
        if self.action_type == "joint_pos":
            return action[:7]
        pose = np.clip(action[:4], _GRIP_POSE_LOW[:4], _GRIP_POSE_HIGH[:4])
        self._ik_q = self._ik.solve(self._ik_q, pose[:3], down_rotation(pose[3]))
        return self._ik_q

    def render(self) -> np.ndarray | None:
        """The cameras side by side at observation size (reuses this step's frames if rendered)."""
        if self.render_mode is None:
            return None
        if not self._frames:
            self._frames = self._render_cameras()
        return np.concatenate([self._frames[cam] for cam in self.cameras], axis=1)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ----------------------------------------------------------------------------- state
    def agent_pos(self) -> np.ndarray:
        """The 7 arm joint positions (rad) and the gripper opening in [0, 1]."""
        opening = self.data.qpos[self._finger_qpos].sum() / (2 * FINGER_MAX)
        return np.append(self.data.qpos[self._arm_qpos], opening).astype(np.float32)

    def privileged_state(self) -> dict[str, np.ndarray]:
        """Named object poses from the simulator and the grip site's position (``grip_pos``), for scripted
        experts and failure analyses (not an observation)."""
        return {**self._task.privileged_state(self.model, self.data), "grip_pos": self.data.site(GRIP_SITE).xpos.copy()}

    @property
    def task_spec(self) -> Task:
        """The task object: objects, success predicates, ``environment_state`` layout."""
        return self._task

    @property
    def subtask_names(self) -> tuple[str, ...]:
        return self._task.subtasks

    def _update_subtasks(self) -> bool:
        current = self._task.evaluate(self.model, self.data)
        for name, value in current.items():
            self._achieved[name] |= value
        return bool(current[self._task.subtasks[-1]])

    def _info(self, success: bool) -> dict[str, Any]:
        return {"is_success": success, "subtasks": dict(self._achieved)}

    def _observation(self) -> dict[str, Any]:
        self._frames = {}
        obs: dict[str, Any] = {"agent_pos": self.agent_pos()}
        if "environment_state" in self.observation_space.spaces:
            state = self._task.environment_state(self.model, self.data)
            if self.sort_distractors:
                state = self._task.distractors_by_position(state)
            if self.object_offsets:
                offsets = self._task.offsets(self.model, self.data)
                fine = [np.tanh(offsets / FINE_OFFSET_SCALE)] if self.fine_offsets else []
                state = np.concatenate([state, offsets, *fine])
            obs["environment_state"] = state.astype(np.float32)
        if "pixels" in self.observation_space.spaces:
            self._frames = self._render_cameras()
            obs["pixels"] = dict(self._frames)
        return obs

    def _render_cameras(self) -> dict[str, np.ndarray]:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.observation_height, self.observation_width)
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            logger.debug("created a %dx%d renderer", self.observation_width, self.observation_height)
        frames = {}
        for cam in self.cameras:
            self._renderer.update_scene(self.data, camera=cam)
            frames[cam] = self._renderer.render().copy()
        return frames


__all__ = ["PandaEnv", "TASKS", "OBS_TYPES", "ACTION_TYPES", "CONTROL_HZ"]

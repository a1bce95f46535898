"""LeRobot ``EnvConfig`` for the suite: ``--env.type=panda``.

Registered when LeRobot's plugin discovery imports ``lerobot_env_panda`` (or on importing this
module). Mirrors LeRobot's own ``aloha``/``pusht`` configs: ``features`` holds the env-side
shapes (images channel-last), ``features_map`` maps env keys to policy keys:

| env key             | policy key                        | when                                  |
|---------------------|-----------------------------------|---------------------------------------|
| ``action``          | ``action`` (8, or 5 with ``grip_pose``)| always                           |
| ``agent_pos``       | ``observation.state`` (8)         | always                                |
| ``environment_state``| ``observation.environment_state``| ``obs_type`` ``state``/``pixels_state`` |
| ``pixels/top``      | ``observation.images.top``        | ``obs_type`` with pixels              |
| ``pixels/front``    | ``observation.images.front``      | ``obs_type`` with pixels              |
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from lerobot_env_panda.panda_env import ACTION_DIMS, ACTION_TYPES, CONTROL_HZ, OBS_TYPES
from lerobot_env_panda.scene import CAMERAS
from lerobot_env_panda.tasks import TASKS


@EnvConfig.register_subclass("panda")
@dataclass
class PandaEnvConfig(EnvConfig):
    """Franka Panda suite config.

    Args:
        task: one of ``BoxLid-v0``, ``StackCubes-v0``, ``RingInsertion-v0``.
        fps: control rate; must equal the env's (20 Hz).
        episode_length: time limit in control steps (the experts need 85-150; 300 leaves a slower
            learned policy room).
        obs_type: ``pixels_agent_pos`` (default, like the paper), ``state`` or ``pixels_state``.
        render_mode: ``rgb_array`` (used by lerobot-eval's videos).
        observation_height: camera image height in pixels.
        observation_width: camera image width in pixels.
        object_offsets: ``environment_state`` also holds the moved object's offsets from the grip site
            and from its goal (see ``PandaEnv``); the dataset must have been recorded the same way.
        fine_offsets: with ``object_offsets``, ``environment_state`` also holds ``tanh(offset / 1 cm)`` of
            each offset: a normalization over the whole workspace makes the last millimetres of a
            placement a few hundredths of a unit, these make them tenths (see ``PandaEnv``); recorded
            with ``lerobot-panda-record --object-offsets --fine-offsets``.
        action_type: ``joint_pos`` (default, the paper's: 7 arm joint targets and the gripper) or
            ``grip_pose`` (the grip site's x, y, z, yaw and the gripper, solved by the env's IK); the
            dataset must have been recorded with the same (``lerobot-panda-record --action-type``).
        sort_distractors: ``environment_state`` lists RingInsertion's green and blue rings and stands by
            position instead of by colour (see ``PandaEnv``; no effect on the other tasks); the dataset
            must have been recorded the same way (``lerobot-panda-record --sort-distractors``).
    """

    task: str | None = "StackCubes-v0"
    fps: int = CONTROL_HZ
    episode_length: int = 300
    obs_type: str = "pixels_agent_pos"
    render_mode: str = "rgb_array"
    observation_height: int = 128
    observation_width: int = 128
    object_offsets: bool = False
    fine_offsets: bool = False
    action_type: str = "joint_pos"
    sort_distractors: bool = False
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(8,)),
        }
    )
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "environment_state": OBS_ENV_STATE,
            **{f"pixels/{cam}": f"{OBS_IMAGES}.{cam}" for cam in CAMERAS},
        }
    )

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"`task` {self.task!r} is unknown; choose one of {sorted(TASKS)}")
        if self.obs_type not in OBS_TYPES:
            raise ValueError(f"`obs_type` {self.obs_type!r} is unknown; choose one of {OBS_TYPES}")
        if self.fps != CONTROL_HZ:
            raise ValueError(f"`fps` ({self.fps}) must equal the env control rate ({CONTROL_HZ})")
        if self.action_type not in ACTION_TYPES:
            raise ValueError(f"`action_type` {self.action_type!r} is unknown; choose one of {ACTION_TYPES}")
        self.features[ACTION] = PolicyFeature(type=FeatureType.ACTION, shape=(ACTION_DIMS[self.action_type],))
        if self.episode_length < 1:
            raise ValueError(f"`episode_length` ({self.episode_length}) must be >= 1")
        if self.obs_type in ("state", "pixels_state"):
            dim = len(TASKS[self.task].state_names(self.object_offsets, fine_offsets=self.fine_offsets))
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(dim,))
        if self.obs_type in ("pixels_agent_pos", "pixels_state"):
            shape = (self.observation_height, self.observation_width, 3)
            for cam in CAMERAS:
                self.features[f"pixels/{cam}"] = PolicyFeature(type=FeatureType.VISUAL, shape=shape)

    @property
    def package_name(self) -> str:
        return "lerobot_env_panda"

    @property
    def gym_kwargs(self) -> dict:
        return {
            "obs_type": self.obs_type,
            "render_mode": self.render_mode,
            "observation_width": self.observation_width,
            "observation_height": self.observation_height,
            "object_offsets": self.object_offsets,
            "fine_offsets": self.fine_offsets,
            "action_type": self.action_type,
            "sort_distractors": self.sort_distractors,
            "max_episode_steps": self.episode_length,
        }

"""MuJoCo Franka Panda table-top suite for LeRobot: ``BoxLid-v0``, ``StackCubes-v0``, ``RingInsertion-v0``.

Importing the package registers the gym ids ``lerobot_env_panda/<task>``. When LeRobot is
already imported (its plugin discovery imports this package by its distribution name), the
``panda`` ``EnvConfig`` is registered too; otherwise LeRobot is never imported.

``MUJOCO_GL`` defaults to ``egl`` (headless rendering) unless it is already set.
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402

from lerobot_env_panda.tasks import TASKS  # noqa: E402

__version__ = "0.1.0"
DEFAULT_EPISODE_STEPS = 300  # 15 s at 20 Hz; the experts need 85-150 steps

for _name in TASKS:
    _id = f"lerobot_env_panda/{_name}"
    if _id not in gym.registry:
        gym.register(
            id=_id,
            entry_point="lerobot_env_panda.panda_env:PandaEnv",
            max_episode_steps=DEFAULT_EPISODE_STEPS,
            kwargs={"task": _name},
        )

if "lerobot" in sys.modules:
    from lerobot_env_panda import configs  # noqa: E402,F401  (registers EnvConfig "panda")

__all__ = ["TASKS", "DEFAULT_EPISODE_STEPS", "__version__"]

"""Scripted experts that solve each task from privileged simulator state.

``make_expert(env)`` right after ``env.reset(seed=...)`` returns ``expert(obs) -> action``;
``make_expert(env, misses=rng)`` the perturbed expert, ``make_expert(env, pauses=False)`` the one
without its in-place re-aims, ``make_expert(env, grasp_misses=rng)`` the one that pinches off-centre
(see ``experts.base``).
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from lerobot_env_panda.experts.base import Phase, WaypointExpert
from lerobot_env_panda.experts.box_lid import box_lid_phases
from lerobot_env_panda.experts.ring_insertion import ring_insertion_phases
from lerobot_env_panda.experts.stack_cubes import stack_cubes_phases
from lerobot_env_panda.panda_env import PandaEnv

PHASES: dict[str, Callable[[], list[Phase]]] = {
    "BoxLid-v0": box_lid_phases,
    "StackCubes-v0": stack_cubes_phases,
    "RingInsertion-v0": ring_insertion_phases,
}


def make_expert(
    env: gym.Env,
    misses: np.random.Generator | None = None,
    pauses: bool = True,
    grasp_misses: np.random.Generator | None = None,
) -> WaypointExpert:
    """Expert for ``env`` (a ``PandaEnv``, possibly wrapped) in the state it was just reset to; with
    ``misses``, perturbed: it misses the waypoints its task's phases give a ``miss`` radius; with
    ``pauses=False``, it skips the phases marked ``pause``; with ``grasp_misses``, it pinches off the
    object's centre by up to the ``grasp_miss`` of its phases."""
    base = env.unwrapped
    if not isinstance(base, PandaEnv):
        raise TypeError(f"`env` must be a lerobot_env_panda PandaEnv, found {type(base).__name__}")
    return WaypointExpert(base, PHASES[base.task](), misses=misses, pauses=pauses, grasp_misses=grasp_misses)


__all__ = ["PHASES", "WaypointExpert", "make_expert"]

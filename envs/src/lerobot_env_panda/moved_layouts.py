"""Moved layouts in the simulator: an env whose every reset moves the picked object and its goal, and whether
joint targets played open loop there do the task (`lerobot-panda-move-demos --verify`).

A moved copy is made by kinematics alone; playing its joint targets on the layout it was moved to is the
check that the grasp and the contacts still work out there. The layout is the demo's own seed with the two
objects re-posed before the first step, so the demos must be the recorder's (`layout_seeds`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np

from lerobot_env_panda.record_commit import STATE_FILE, read_state
from lerobot_env_panda.tasks.base import quat_yaw, yaw_quat

if TYPE_CHECKING:
    from lerobot_env_panda.moved_demos import Move

HOLD = 50  # steps a play holds its last target: the recorded episode stops at its success step
START_TOLERANCE = 1e-4  # an episode starts on a layout if its first environment_state is this close


def _turn(data, adr: int, yaw: float) -> None:
    """Turn the free body whose qpos starts at `adr` by `yaw` about the vertical."""
    data.qpos[adr + 3 : adr + 7] = yaw_quat(quat_yaw(data.qpos[adr + 3 : adr + 7]) + yaw)


def _repose_ring(model, data, move: Move) -> None:
    adr = model.joint("ring_red").qposadr[0]
    data.qpos[adr : adr + 2] += move.pick
    _turn(data, adr, move.yaw)
    model.body_pos[model.body("stand_red").id][:2] += move.goal  # the stand is fixed: a body of the model


def _repose_cubes(model, data, move: Move) -> None:
    for joint, xy, yaw in (("cube_pick", move.pick, move.yaw), ("cube_base", move.goal, move.goal_yaw)):
        adr = model.joint(joint).qposadr[0]
        data.qpos[adr : adr + 2] += xy
        _turn(data, adr, yaw)


REPOSE = {"RingInsertion-v0": _repose_ring, "StackCubes-v0": _repose_cubes}


def moved_env(task_name: str, move: Move | None) -> gym.Env:
    """A state env of `task_name` (with the object offsets) whose reset lays out its seed's layout, then moves
    the picked object and its goal by `move`. Make one per layout: the ring's stand moves in the model."""
    env = gym.make(f"lerobot_env_panda/{task_name}", obs_type="state", object_offsets=True)
    task = env.unwrapped.task_spec
    randomize = type(task).randomize.__get__(task)

    def moved(model, data, rng):
        randomize(model, data, rng)
        REPOSE[task_name](model, data, move)

    if move is not None:
        task.randomize = moved
    return env


def starts_on(obs: dict, start: np.ndarray) -> bool:
    """Whether an env's first observation is `start`, an episode's first environment_state (demos without the
    object offsets list a prefix of the env's entries)."""
    return bool(np.allclose(obs["environment_state"][: len(start)], start, atol=START_TOLERANCE))


def plays_out(task_name: str, seed: int, move: Move | None, targets: np.ndarray, start: np.ndarray) -> bool:
    """Whether the joint targets (frames, 8), played open loop on layout `seed` moved by `move`, do the task.
    Raises ValueError if that layout is not where the episode (first environment_state `start`) begins."""
    env = moved_env(task_name, move)
    try:
        obs, _ = env.reset(seed=seed)
        if not starts_on(obs, start):
            raise ValueError(f"layout seed {seed} is not where the episode starts")
        for action in (*targets, *[targets[-1]] * HOLD):
            _, _, success, truncated, _ = env.step(action)
            if success or truncated:
                return bool(success)
        return False
    finally:
        env.close()


def layout_seeds(demos: Path, task_name: str, starts: Sequence[np.ndarray]) -> list[int]:
    """The layout seed of each episode of the recorder's dataset at `demos`, whose first environment_states
    are `starts`: the seeds it drew in order (its `record_commit.STATE_FILE`), those of discarded attempts skipped
    where the layout is not the next episode's."""
    state = read_state(Path(demos))
    if not state:
        raise ValueError(f"{demos} has no {STATE_FILE}: only lerobot-panda-record's demos can be verified")
    if state.get("seed_list"):
        drawn = state["seed_list"]
    else:
        drawn = range(state["next_seed"] - len(starts) - state["discarded"], state["next_seed"])
    seeds, candidates = [], iter(drawn)
    env = moved_env(task_name, None)
    try:
        for index, start in enumerate(starts):
            seed = next((s for s in candidates if starts_on(env.reset(seed=s)[0], start)), None)
            if seed is None:
                raise ValueError(f"episode {index} of {demos} starts on none of the layouts its recorder drew")
            seeds.append(seed)
    finally:
        env.close()
    return seeds

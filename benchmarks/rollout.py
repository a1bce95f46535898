"""A checkpoint's episodes in a hand-written control loop (LeRobot's processors around `select_action`,
as `examples/5_control_loop.py`), yielding the simulator state after every step so a failure analysis
can watch what the policy did, not only whether it succeeded."""

from collections.abc import Callable, Iterator, Sequence

import gymnasium as gym
import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation
from lerobot_env_panda.configs import PandaEnvConfig
from measure import checkpoint_action_type, checkpoint_config, checkpoint_offsets, load_checkpoint
from profiles import PROFILES
from tqdm import tqdm


def steps(
    policy, pre, post, env, seed: int, observe: Callable[[dict], dict] | None = None
) -> Iterator[tuple[np.ndarray, dict, dict, dict]]:
    """Roll out one episode from `env.reset(seed=seed)`; yields (action, info, privileged state, the
    observation it led to) per step. `observe` edits what the policy is shown (a copy of each observation;
    the simulator is untouched)."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    done = False
    while not done:
        shown = observe({k: np.array(v) for k, v in obs.items()}) if observe else obs
        batch = preprocess_observation({k: np.asarray(v)[None] for k, v in shown.items()})
        batch["task"] = [env.unwrapped.task_description]
        with torch.inference_mode():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        yield action, info, env.unwrapped.privileged_state(), obs


def ensembled_overrides(checkpoint: str) -> dict:
    """The `cpu` profile's evaluation settings for a checkpoint (a new chunk every step, chunks averaged);
    QIL with its `prior` latent."""
    overrides = dict(PROFILES["cpu"].eval_overrides)
    if checkpoint_config(checkpoint)["type"] == "qil":
        overrides["latent_source"] = "prior"
    return overrides


def checkpoint_env_config(checkpoint: str, task: str, sort_distractors: bool = False) -> PandaEnvConfig:
    """The state env `task` a checkpoint was trained for: its object offsets and its action space."""
    return PandaEnvConfig(
        task=task,
        obs_type="state",
        **checkpoint_offsets(checkpoint, task),
        action_type=checkpoint_action_type(checkpoint),
        sort_distractors=sort_distractors,
    )


def roll_out_sets(
    checkpoint: str,
    task: str,
    episode: Callable[..., dict],
    seed_sets: dict[str, Sequence[int]],
    overrides: dict | None = None,
    env_task: str | None = None,
    sort_distractors: bool = False,
) -> dict[str, list[dict]]:
    """Load the checkpoint (trained on `task`, state observations) and the env once and run
    `episode(policy, pre, post, env, seed)` for every seed of every set; `env_task` swaps in a variant
    of `task`'s scene (the same observations and actions as the checkpoint was trained on). The env's
    `sort_distractors` leaves the observation's shape as it is, so the caller says whether it was on."""
    env_cfg = checkpoint_env_config(checkpoint, task, sort_distractors)
    policy, pre, post = load_checkpoint(checkpoint, {"device": "cpu", **(overrides or {})}, env_cfg=env_cfg)
    env = gym.make(f"lerobot_env_panda/{task}", task=env_task or task, **env_cfg.gym_kwargs)
    try:
        return {
            name: [episode(policy, pre, post, env, s) for s in tqdm(seeds, desc=name)]
            for name, seeds in seed_sets.items()
        }
    finally:
        env.close()

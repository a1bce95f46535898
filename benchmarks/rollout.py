"""One episode of a checkpoint in a hand-written control loop (LeRobot's processors around
`select_action`, as `examples/5_control_loop.py`), yielding the simulator state after every step so a
failure analysis can watch what the policy did, not only whether it succeeded."""

from collections.abc import Iterator

import numpy as np
import torch
from lerobot.envs.utils import preprocess_observation


def steps(policy, pre, post, env, seed: int) -> Iterator[tuple[np.ndarray, dict, dict]]:
    """Roll out one episode from `env.reset(seed=seed)`; yields (action, info, privileged state) per step."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    done = False
    while not done:
        batch = preprocess_observation({k: np.asarray(v)[None] for k, v in obs.items()})
        batch["task"] = [env.unwrapped.task_description]
        with torch.inference_mode():
            action = post(policy.select_action(pre(batch)))[0].numpy()
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        yield action, info, env.unwrapped.privileged_state()

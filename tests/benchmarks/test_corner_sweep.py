"""corner_sweep.py's re-posing of the red ring: only the ring moves, as asked, and a new variant replaces the last."""

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other


def test_repose_moves_only_the_red_ring_and_does_not_stack():
    from corner_sweep import repose

    env = gym.make("lerobot_env_panda/RingInsertion-v0", obs_type="state")
    try:
        laid_out = env.reset(seed=100001)[0]["environment_state"]  # a corner layout: y < 0.15 m, yaw < 0
        assert laid_out[1] < 0.15 and laid_out[3] < 0
        repose(env, yaw=np.radians(12), mirror_y=True)
        moved = env.reset(seed=100001)[0]["environment_state"]
        np.testing.assert_allclose(moved[[1, 3]], [0.3 - laid_out[1], np.radians(12)], atol=1e-6)
        np.testing.assert_array_equal(np.delete(moved, [1, 3]), np.delete(laid_out, [1, 3]))
        repose(env, mirror_yaw=True)  # the last variant's y and yaw are gone, not applied twice
        again = env.reset(seed=100001)[0]["environment_state"]
        np.testing.assert_allclose(again[[1, 3]], [laid_out[1], -laid_out[3]], atol=1e-6)
    finally:
        env.close()


def test_the_expert_closes_on_the_rings_centre_square_to_its_faces_at_any_yaw():
    """`attempt`'s close point and yaw error are measured as the expert's grasp defines them: ~0 and 0."""
    import torch
    from corner_sweep import attempt
    from lerobot_env_panda.experts import make_expert

    class Expert:  # the scripted expert behind the policy interface `rollout.steps` drives
        def __init__(self, env):
            self.env = env

        def reset(self):
            self.act = make_expert(self.env.unwrapped)

        def select_action(self, batch):
            return torch.as_tensor(self.act(None))[None]

    env = gym.make("lerobot_env_panda/RingInsertion-v0", obs_type="state")
    try:
        for change in ({}, {"yaw": np.radians(-12)}):
            result = attempt(Expert(env), lambda b: b, lambda a: a, env, 100001, change)
            assert result["picked"]
            assert result["offset_mm"] < 1.0 and abs(result["yaw_error_deg"]) < 0.5
    finally:
        env.close()

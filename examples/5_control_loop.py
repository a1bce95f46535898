"""Run a QIL checkpoint in a hand-written control loop, the way any other LeRobot pipeline would:
LeRobot's `make_policy` + `make_pre_post_processors`, a plain Gymnasium env, no lerobot-eval.

    python examples/5_control_loop.py --checkpoint outputs/demo/train/checkpoints/last/pretrained_model
"""

import argparse

import gymnasium as gym
import numpy as np
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.envs.utils import preprocess_observation
from lerobot.policies.factory import make_policy, make_pre_post_processors
from lerobot.utils.import_utils import register_third_party_plugins

register_third_party_plugins()  # imports lerobot_policy_qil and lerobot_env_panda (type `panda`)
from lerobot_env_panda.configs import PandaEnvConfig  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--task", default="StackCubes-v0")
    parser.add_argument("--obs-type", default="state")
    parser.add_argument("--latent-source", default=None, help="override: recent_actions or prior")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=100_000)
    args = parser.parse_args()

    cfg = PreTrainedConfig.from_pretrained(args.checkpoint)
    cfg.pretrained_path = args.checkpoint
    cfg.device = "cpu"
    if args.latent_source:
        cfg.latent_source = args.latent_source
    env_cfg = PandaEnvConfig(task=args.task, obs_type=args.obs_type)
    policy = make_policy(cfg, env_cfg=env_cfg)
    preprocess, postprocess = make_pre_post_processors(cfg, pretrained_path=args.checkpoint)

    env = gym.make(f"lerobot_env_panda/{args.task}", obs_type=args.obs_type, max_episode_steps=env_cfg.episode_length)
    successes = []
    for episode in range(args.episodes):
        obs, info = env.reset(seed=args.seed + episode)
        policy.reset()  # clears the action queue and QIL's executed-action history
        done = False
        while not done:
            batch = preprocess_observation(
                {
                    k: np.asarray(v)[None] if not isinstance(v, dict) else {c: im[None] for c, im in v.items()}
                    for k, v in obs.items()
                }
            )
            batch["task"] = [env.unwrapped.task_description]
            with torch.inference_mode():
                action = postprocess(policy.select_action(preprocess(batch)))
            obs, reward, terminated, truncated, info = env.step(action[0].numpy())
            done = terminated or truncated
        successes.append(bool(info["is_success"]))
        print(f"episode {episode}: success={successes[-1]} subtasks={info['subtasks']}")
    print(f"success rate: {np.mean(successes):.0%} over {len(successes)} episodes")
    env.close()


if __name__ == "__main__":
    main()

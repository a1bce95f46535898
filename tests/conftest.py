"""Shared fixtures: a tiny QIL config and a tiny on-disk LeRobotDataset (images + joint state)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

VENV_BIN = Path(sys.executable).parent
TINY_POLICY_ARGS = [
    "--policy.dim_model=32",
    "--policy.n_heads=2",
    "--policy.dim_feedforward=64",
    "--policy.n_encoder_layers=1",
    "--policy.n_vae_encoder_layers=1",
    "--policy.latent_dim=8",
    "--policy.codebook_size=8",
    "--policy.chunk_size=5",
    "--policy.n_action_steps=5",
    "--policy.vision_backbone=resnet18",
    "--policy.device=cpu",
    "--policy.push_to_hub=false",
]
TASK_STRINGS = ("reach the left target", "reach the right target")


def tiny_config(**overrides):
    """A QILConfig small enough to train in milliseconds, with state + env-state + one 32x32 camera."""
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_policy_qil import QILConfig

    fields = dict(
        dim_model=32,
        n_heads=2,
        dim_feedforward=64,
        n_encoder_layers=1,
        n_vae_encoder_layers=1,
        latent_dim=8,
        codebook_size=8,
        chunk_size=5,
        n_action_steps=5,
        dropout=0.0,
        device="cpu",
    )
    with_image = overrides.pop("with_image", True)
    fields.update(overrides)
    config = QILConfig(**fields)
    config.input_features = {
        "observation.state": PolicyFeature(FeatureType.STATE, (8,)),
        "observation.environment_state": PolicyFeature(FeatureType.ENV, (6,)),
    }
    if with_image:
        config.input_features["observation.images.top"] = PolicyFeature(FeatureType.VISUAL, (3, 32, 32))
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (8,))}
    return config


def random_batch(config, batch_size: int = 4, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    batch = {
        key: torch.randn(batch_size, *ft.shape, generator=g)
        for key, ft in config.input_features.items()
        if not key.startswith("observation.images")
    }
    for key in config.image_features:
        batch[key] = torch.rand(batch_size, *config.input_features[key].shape, generator=g)
    batch["action"] = torch.randn(batch_size, config.chunk_size, 8, generator=g)
    batch["action_is_pad"] = torch.zeros(batch_size, config.chunk_size, dtype=torch.bool)
    return batch


def write_tiny_dataset(root: Path, episodes: int = 4, frames: int = 24) -> Path:
    """Write a real LeRobotDataset (v3) whose actions follow the state toward an episode-specific target."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {
        "observation.images.top": {
            "dtype": "image",
            "shape": (32, 32, 3),
            "names": ["height", "width", "channel"],
        },
        "observation.state": {"dtype": "float32", "shape": (8,), "names": [f"q{i}" for i in range(8)]},
        "observation.environment_state": {
            "dtype": "float32",
            "shape": (6,),
            "names": [f"e{i}" for i in range(6)],
        },
        "action": {"dtype": "float32", "shape": (8,), "names": [f"q{i}" for i in range(8)]},
    }
    dataset = LeRobotDataset.create("local/qil_tiny", fps=10, features=features, root=root, use_videos=False)
    rng = np.random.default_rng(0)
    for episode in range(episodes):
        target = rng.uniform(-1, 1, size=8).astype(np.float32)
        state = np.zeros(8, dtype=np.float32)
        env_state = np.concatenate([target[:3], rng.uniform(-1, 1, 3)]).astype(np.float32)
        for _ in range(frames):
            action = (state + 0.2 * (target - state)).astype(np.float32)
            image = np.full((32, 32, 3), int(127 + 120 * target[0]), dtype=np.uint8)
            dataset.add_frame(
                {
                    "observation.images.top": image,
                    "observation.state": state.copy(),
                    "observation.environment_state": env_state,
                    "action": action,
                    "task": TASK_STRINGS[episode % 2],
                }
            )
            state = action
        dataset.save_episode()
    dataset.finalize()
    return root


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    return write_tiny_dataset(tmp_path_factory.mktemp("data") / "qil_tiny")


def run_cli(args: list[str], cwd: Path, timeout: int = 600) -> subprocess.CompletedProcess:
    """Run a console script of this venv (lerobot-train, lerobot-eval, ...) and fail with its output."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl", "WANDB_MODE": "disabled"}
    result = subprocess.run(
        [str(VENV_BIN / args[0]), *args[1:]],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if result.returncode != 0:
        raise AssertionError(
            f"{args[0]} failed ({result.returncode}):\n{result.stdout[-4000:]}\n{result.stderr[-6000:]}"
        )
    return result


@pytest.fixture(scope="session")
def trained_checkpoint(tiny_dataset, tmp_path_factory) -> Path:
    """A real `lerobot-train --policy.type=qil` run on the tiny dataset; returns its last checkpoint dir."""
    out = tmp_path_factory.mktemp("train") / "run"
    result = run_cli(
        [
            "lerobot-train",
            "--policy.type=qil",
            *TINY_POLICY_ARGS,
            "--dataset.repo_id=local/qil_tiny",
            f"--dataset.root={tiny_dataset}",
            f"--output_dir={out}",
            "--steps=6",
            "--batch_size=4",
            "--save_freq=6",
            "--log_freq=2",
            "--num_workers=0",
            "--env_eval_freq=0",
            "--wandb.enable=false",
        ],
        cwd=out.parent,
    )
    (out / "train.log").write_text(result.stdout + result.stderr)
    return out / "checkpoints" / "last" / "pretrained_model"

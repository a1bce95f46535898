"""Helpers for the Panda suite tests: subprocess environment, CLI runner, tiny ACT builder."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

VENV_BIN = Path(sys.executable).parent
TASK_IDS = ("BoxLid-v0", "StackCubes-v0", "RingInsertion-v0")

TINY_ACT = """
import sys, torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.act.configuration_act import ACTConfig
from lerobot.policies.act.modeling_act import ACTPolicy
from lerobot.policies.factory import make_pre_post_processors

out, env_dim, image_size = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
inputs = {"observation.state": PolicyFeature(FeatureType.STATE, (8,))}
if env_dim:
    inputs["observation.environment_state"] = PolicyFeature(FeatureType.ENV, (env_dim,))
for cam in ("top", "front") if image_size else ():
    inputs[f"observation.images.{cam}"] = PolicyFeature(FeatureType.VISUAL, (3, image_size, image_size))
action = {"action": PolicyFeature(FeatureType.ACTION, (8,))}
cfg = ACTConfig(
    dim_model=32, n_heads=2, dim_feedforward=64, n_encoder_layers=1, n_decoder_layers=1,
    chunk_size=5, n_action_steps=5, use_vae=False, pretrained_backbone_weights=None,
    device="cpu", push_to_hub=False, input_features=inputs, output_features=action,
)
def stat_shape(ft):
    return (ft.shape[0], 1, 1) if ft.type is FeatureType.VISUAL else ft.shape
stats = {
    key: {"mean": torch.zeros(stat_shape(ft)), "std": torch.ones(stat_shape(ft))}
    for key, ft in {**inputs, **action}.items()
}
pre, post = make_pre_post_processors(cfg, dataset_stats=stats)
for obj in (ACTPolicy(cfg), pre, post):
    obj.save_pretrained(out)
"""


def subprocess_env() -> dict[str, str]:
    """Environment for CLI subprocesses: offline, headless GL, venv first on PATH."""
    env = dict(os.environ)
    env.update(MUJOCO_GL="egl", HF_HUB_OFFLINE="1", PATH=f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}")
    return env


def run_cli(args: list[str], timeout: float = 300, check: bool = True, **kwargs: object) -> subprocess.CompletedProcess:
    """Run a CLI from the venv; on failure the assertion shows its output tail."""
    result = subprocess.run(args, env=subprocess_env(), capture_output=True, text=True, timeout=timeout, **kwargs)
    if check:
        assert result.returncode == 0, (
            f"{args[0]} exited {result.returncode}:\n{result.stdout[-3000:]}\n{result.stderr[-5000:]}"
        )
    return result

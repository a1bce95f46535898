"""Fixtures for the Panda suite tests: env factory, tiny ACT policy."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.envs.helpers import TINY_ACT, subprocess_env

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture
def make_env():
    """Factory for unwrapped ``PandaEnv``s that are closed after the test."""
    from lerobot_env_panda.panda_env import PandaEnv

    envs = []

    def factory(task: str = "StackCubes-v0", **kwargs) -> PandaEnv:
        kwargs.setdefault("obs_type", "state")
        env = PandaEnv(task, **kwargs)
        envs.append(env)
        return env

    yield factory
    for env in envs:
        env.close()


@pytest.fixture(scope="session")
def tiny_act_state_policy(tmp_path_factory) -> Path:
    """A randomly initialised tiny ACT for ``StackCubes-v0`` with ``obs_type=state`` (7-d env state)."""
    out = tmp_path_factory.mktemp("tiny_act")
    subprocess.run([sys.executable, "-c", TINY_ACT, str(out), "7", "0"], env=subprocess_env(), check=True, timeout=120)
    return out


@pytest.fixture(scope="session")
def tiny_act_pixel_policy(tmp_path_factory) -> Path:
    """A randomly initialised tiny ACT (ResNet-18, no pretrained weights) on both 64x64 cameras + agent_pos."""
    out = tmp_path_factory.mktemp("tiny_act_pixels")
    subprocess.run([sys.executable, "-c", TINY_ACT, str(out), "0", "64"], env=subprocess_env(), check=True, timeout=120)
    return out

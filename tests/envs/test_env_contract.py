"""Gymnasium + LeRobot env contract of the Panda suite: spaces, seeding, info, bad actions."""

from __future__ import annotations

import ast
import inspect
import re
import subprocess
import sys

import gymnasium as gym
import lerobot_env_panda
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from lerobot_env_panda.panda_env import CONTROL_HZ, HOME_QPOS, OBS_TYPES, PandaEnv

from tests.envs.helpers import TASK_IDS


@pytest.mark.parametrize("task", TASK_IDS)
def test_registered_ids_make_envs_with_time_limit(task):
    env = gym.make(f"lerobot_env_panda/{task}", obs_type="state", max_episode_steps=7)
    try:
        assert env.spec.max_episode_steps == 7
        assert env.unwrapped.task == task
        assert env.unwrapped.task_description.endswith(".")
        assert env.metadata["render_fps"] == CONTROL_HZ
        env.reset(seed=0)
        truncated = False
        for _ in range(7):
            _, _, terminated, truncated, _ = env.step(np.append(HOME_QPOS, 1.0))
            assert not terminated
        assert truncated
    finally:
        env.close()
    assert gym.spec(f"lerobot_env_panda/{task}").max_episode_steps == lerobot_env_panda.DEFAULT_EPISODE_STEPS


@pytest.mark.parametrize("task", TASK_IDS)
@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_gymnasium_env_checker(make_env, task, obs_type):
    env = make_env(task, obs_type=obs_type, observation_width=32, observation_height=24)
    check_env(env, skip_render_check=False)


@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_observation_keys_shapes_and_dtypes(make_env, obs_type):
    env = make_env("RingInsertion-v0", obs_type=obs_type, observation_width=40, observation_height=24)
    obs, info = env.reset(seed=1)
    assert obs in env.observation_space
    assert obs["agent_pos"].shape == (8,) and obs["agent_pos"].dtype == np.float32
    assert ("environment_state" in obs) == (obs_type != "pixels_agent_pos")
    assert ("pixels" in obs) == (obs_type != "state")
    if "environment_state" in obs:
        assert obs["environment_state"].shape == (len(env.task_spec.env_state_names),) == (14,)
    if "pixels" in obs:
        assert set(obs["pixels"]) == {"top", "front"}
        for image in obs["pixels"].values():
            assert image.shape == (24, 40, 3) and image.dtype == np.uint8
            assert image.std() > 5, "a camera rendered a flat image"


@pytest.mark.parametrize(
    ("task", "dim", "with_offsets"), [("BoxLid-v0", 8, 11), ("StackCubes-v0", 7, 13), ("RingInsertion-v0", 14, 20)]
)
def test_environment_state_size_is_fixed_per_task(make_env, task, dim, with_offsets):
    plain, offsets = make_env(task), make_env(task, object_offsets=True)
    assert offsets.observation_space["environment_state"].shape == (with_offsets,)
    for seed in range(3):
        obs, _ = plain.reset(seed=seed)
        obs_offsets, _ = offsets.reset(seed=seed)
        assert obs["environment_state"].shape == (dim,)
        assert np.all(np.isfinite(obs_offsets["environment_state"]))
        np.testing.assert_array_equal(obs_offsets["environment_state"][:dim], obs["environment_state"])


def test_state_obs_never_creates_a_renderer(make_env):
    env = make_env("StackCubes-v0", obs_type="state")
    obs, _ = env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env._renderer is None
    frame = env.render()
    assert frame.shape == (128, 256, 3)


def test_renderer_is_created_lazily(make_env):
    env = make_env("StackCubes-v0", obs_type="pixels_agent_pos", observation_width=16, observation_height=16)
    assert env._renderer is None
    env.reset(seed=0)
    assert env._renderer is not None


@pytest.mark.parametrize("task", TASK_IDS)
def test_same_seed_same_episode(make_env, task):
    env_a, env_b = make_env(task), make_env(task)
    rng = np.random.default_rng(0)
    actions = [np.append(HOME_QPOS + rng.normal(0, 0.05, 7), rng.uniform()) for _ in range(5)]
    for env in (env_a, env_b):
        env.reset(seed=123)
    obs_a, _ = env_a.reset(seed=5)
    obs_b, _ = env_b.reset(seed=5)
    np.testing.assert_array_equal(obs_a["environment_state"], obs_b["environment_state"])
    for action in actions:
        obs_a, *_ = env_a.step(action)
        obs_b, *_ = env_b.step(action)
    np.testing.assert_array_equal(obs_a["environment_state"], obs_b["environment_state"])
    np.testing.assert_array_equal(obs_a["agent_pos"], obs_b["agent_pos"])


@pytest.mark.parametrize("task", TASK_IDS)
def test_different_seeds_move_the_objects(make_env, task):
    env = make_env(task)
    states = [env.reset(seed=seed)[0]["environment_state"] for seed in range(4)]
    assert len({tuple(np.round(s, 5)) for s in states}) == 4


@pytest.mark.parametrize("task", TASK_IDS)
def test_info_keys_on_reset_and_step(make_env, task):
    env = make_env(task)
    _, info = env.reset(seed=0)
    assert info["is_success"] is False
    assert set(info["subtasks"]) == set(env.task_spec.subtasks) and len(env.task_spec.subtasks) == 2
    assert not any(info["subtasks"].values())
    _, reward, terminated, truncated, info = env.step(np.append(HOME_QPOS, 1.0))
    assert isinstance(info["is_success"], bool) and isinstance(reward, float)
    assert reward == 0.0 and not terminated and not truncated
    assert all(isinstance(v, bool) for v in info["subtasks"].values())


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.zeros(7), r"Expected \(8,\), found \(7,\)"),
        (np.zeros((2, 8)), r"Expected \(8,\), found \(2, 8\)"),
        (np.append(HOME_QPOS, np.nan), "must be finite"),
        (np.append([np.inf], np.zeros(7)), "must be finite"),
    ],
)
def test_bad_actions_raise_value_error(make_env, action, message):
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_out_of_range_targets_are_clipped(make_env):
    env = make_env()
    env.reset(seed=0)
    env.step(np.full(8, 10.0))
    np.testing.assert_allclose(env.data.ctrl[:7], env.joint_limits[:, 1])
    np.testing.assert_allclose(env.data.ctrl[7:9], 0.04)
    env.step(np.full(8, -10.0))
    np.testing.assert_allclose(env.data.ctrl[:7], env.joint_limits[:, 0])
    np.testing.assert_allclose(env.data.ctrl[7:9], 0.0)


def test_grip_pose_actions_move_the_grip_site_there(make_env):
    env = make_env(action_type="grip_pose")
    env.reset(seed=0)
    assert env.action_space.shape == (5,)
    target = np.array([0.5, -0.1, 0.15])
    for _ in range(40):  # a 2 s hold: the arm trails a jump of 20 cm for about 1.5 s
        env.step(np.array([*target, 0.3, 1.0]))
    np.testing.assert_allclose(env.privileged_state()["grip_pos"], target, atol=2e-3)
    env.step(np.array([0.5, -0.1, -5.0, 0.3, 1.0]))  # below the table: z is clipped to 0
    assert np.all(env.data.ctrl[:7] >= env.joint_limits[:, 0]) and np.all(env.data.ctrl[:7] <= env.joint_limits[:, 1])
    with pytest.raises(ValueError, match=re.escape("Expected (5,), found (8,) (action_type 'grip_pose')")):
        env.step(np.append(HOME_QPOS, 1.0))


def test_agent_pos_reports_joints_and_gripper_opening(make_env):
    env = make_env()
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs["agent_pos"][:7], HOME_QPOS, atol=1e-6)
    assert obs["agent_pos"][7] == pytest.approx(1.0)
    for _ in range(15):
        obs, *_ = env.step(np.append(HOME_QPOS, 0.0))
    assert obs["agent_pos"][7] < 0.05
    np.testing.assert_allclose(obs["agent_pos"][:7], HOME_QPOS, atol=0.01)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"task": "Foo-v0"}, "`task` 'Foo-v0' is unknown"),
        ({"obs_type": "pixels"}, "`obs_type` 'pixels' is unknown"),
        ({"cameras": ("side",)}, "`cameras`"),
        ({"render_mode": "human"}, "`render_mode`"),
        ({"observation_width": 4}, "`observation_width`"),
        ({"action_type": "ee_delta"}, "`action_type` 'ee_delta' is unknown"),
    ],
)
def test_bad_kwargs_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=re.escape(field)):
        PandaEnv(**kwargs)


def _parameter_table() -> dict[str, str]:
    section = sys.modules[PandaEnv.__module__].__doc__.split("## Parameters", 1)[1]
    rows = [line.split("|")[1:-1] for line in section.splitlines() if line.startswith("| ")]
    return {cells[0].strip(): cells[2].strip().strip("`") for cells in rows[1:]}


def test_docstring_parameter_table_matches_signature():
    table = _parameter_table()
    params = inspect.signature(PandaEnv.__init__).parameters
    assert set(table) == set(params) - {"self"}
    for name, value in table.items():
        assert ast.literal_eval(value) == params[name].default, name


def test_importing_the_env_package_does_not_import_lerobot_or_torch():
    code = "import lerobot_env_panda, gymnasium as gym, sys; gym.make('lerobot_env_panda/BoxLid-v0', obs_type='state')"
    code += "; print('lerobot' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False", "False"]

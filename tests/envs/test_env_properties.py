"""Property-based tests of ``PandaEnv``: arbitrary finite actions, seeding, pixel observations.

Hypothesis draws action sequences from three populations: targets inside the joint ranges,
targets a few radians outside them, and any finite float64 (up to +-1.8e308). The env clips
them to the joint ranges, so none may crash it, make the physics unstable (MuJoCo then resets the state silently
and only counts a warning), or put NaN/inf in an observation.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from lerobot_env_panda.panda_env import ACTION_DIM, PandaEnv
from lerobot_env_panda.scene import FINGER_MAX

from tests.envs.helpers import TASK_IDS

SEEDS = st.integers(0, 2**63 - 1)
UNIT = arrays(np.float64, ACTION_DIM, elements=st.floats(0.0, 1.0))
ANY_FINITE = st.floats(allow_nan=False, allow_infinity=False)


@pytest.fixture(scope="module")
def envs():
    """Two ``obs_type="state"`` envs per task, reused across examples (building one costs ~50 ms)."""
    made = {task: (PandaEnv(task, obs_type="state"), PandaEnv(task, obs_type="state")) for task in TASK_IDS}
    yield made
    for pair in made.values():
        for env in pair:
            env.close()


@st.composite
def actions(draw: st.DrawFn, env: PandaEnv) -> np.ndarray:
    """One action: inside the action space, up to 5 rad past its bounds, or any finite float."""
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    kind = draw(st.sampled_from(["inside", "outside", "any"]))
    if kind == "inside":
        return low + draw(UNIT) * (high - low)
    if kind == "outside":
        return low - 5.0 + draw(UNIT) * (high - low + 10.0)
    return draw(arrays(np.float64, ACTION_DIM, elements=ANY_FINITE))


def assert_finite_observation(env: PandaEnv, obs: dict) -> None:
    assert obs in env.observation_space
    assert np.all(np.isfinite(obs["agent_pos"])), obs["agent_pos"]
    assert np.all(np.isfinite(obs["environment_state"])), obs["environment_state"]


@pytest.mark.parametrize("task", TASK_IDS)
@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, data=st.data())
def test_random_actions_never_break_the_simulation(envs, task, seed, data):
    env = envs[task][0]
    obs, _ = env.reset(seed=seed)
    assert_finite_observation(env, obs)
    for action in data.draw(st.lists(actions(env), min_size=1, max_size=20), label="actions"):
        obs, reward, terminated, truncated, info = env.step(action)
        assert_finite_observation(env, obs)
        ctrl = env.data.ctrl
        assert np.all(env.joint_limits[:, 0] <= ctrl[:7]) and np.all(ctrl[:7] <= env.joint_limits[:, 1]), ctrl
        assert np.all(0.0 <= ctrl[7:9]) and np.all(ctrl[7:9] <= FINGER_MAX), ctrl
        assert 0.0 <= reward <= len(env.subtask_names) and isinstance(info["is_success"], bool)
        assert not truncated
    assert env.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0, "the physics went unstable"
    joints, gripper = obs["agent_pos"][:7], obs["agent_pos"][7]
    slack = 0.01  # rad; MuJoCo joint limits are soft constraints
    assert np.all(joints >= env.joint_limits[:, 0] - slack) and np.all(joints <= env.joint_limits[:, 1] + slack)
    assert -0.05 <= gripper <= 1.05, f"gripper opening {gripper} outside [0, 1]"


@pytest.mark.parametrize("task", TASK_IDS)
@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, data=st.data())
def test_reset_with_the_same_seed_reproduces_the_observation(envs, task, seed, data):
    used, fresh = envs[task]
    first, first_info = used.reset(seed=seed)
    for action in data.draw(st.lists(actions(used), max_size=5), label="actions in between"):
        used.step(action)
    again, again_info = used.reset(seed=seed)
    other, _ = fresh.reset(seed=seed)
    for obs in (again, other):
        np.testing.assert_array_equal(obs["agent_pos"], first["agent_pos"])
        np.testing.assert_array_equal(obs["environment_state"], first["environment_state"])
    assert again_info == first_info


@pytest.mark.parametrize("task", TASK_IDS)
@settings(max_examples=25, deadline=None)
@given(seeds=st.lists(SEEDS, min_size=2, max_size=2, unique=True))
def test_different_seeds_place_the_objects_differently(envs, task, seeds):
    env = envs[task][0]
    state_a = env.reset(seed=seeds[0])[0]["environment_state"]
    state_b = env.reset(seed=seeds[1])[0]["environment_state"]
    assert not np.array_equal(state_a, state_b)


@pytest.fixture(scope="module")
def pixel_env():
    env = PandaEnv("StackCubes-v0", obs_type="pixels_agent_pos", observation_width=16, observation_height=12)
    yield env
    env.close()


@settings(max_examples=3, deadline=None)
@given(seed=SEEDS, data=st.data())
def test_pixels_stay_uint8_images_of_the_requested_size(pixel_env, seed, data):
    obs, _ = pixel_env.reset(seed=seed)
    for action in [None, *data.draw(st.lists(actions(pixel_env), min_size=1, max_size=4), label="actions")]:
        if action is not None:
            obs, *_ = pixel_env.step(action)
        assert obs in pixel_env.observation_space
        assert set(obs["pixels"]) == {"top", "front"}
        for image in obs["pixels"].values():
            assert image.dtype == np.uint8 and image.shape == (12, 16, 3)
        assert np.all(np.isfinite(obs["agent_pos"]))

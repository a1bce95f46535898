"""Scripted experts solve each task on a handful of seeds, with smooth joint trajectories."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from lerobot_env_panda.experts import make_expert
from lerobot_env_panda.experts.base import Phase, Pose, WaypointExpert, phases_from
from lerobot_env_panda.experts.ring_insertion import ring_insertion_phases
from lerobot_env_panda.kinematics import ArmIK, down_rotation
from lerobot_env_panda.panda_env import HOME_QPOS
from lerobot_env_panda.scene import GRIP_SITE

from tests.envs.helpers import TASK_IDS

SEEDS = (0, 1, 2, 1000)


def rollout(
    env,
    seed: int,
    max_steps: int = 300,
    misses: np.random.Generator | None = None,
    pauses: bool = True,
    grasp_misses: np.random.Generator | None = None,
):
    obs, info = env.reset(seed=seed)
    expert = make_expert(env, misses=misses, pauses=pauses, grasp_misses=grasp_misses)
    actions, openings = [], []
    for _ in range(max_steps):
        action = expert(obs)
        actions.append(action)
        obs, _, terminated, _, info = env.step(action)
        openings.append(obs["agent_pos"][7])
        if terminated:
            break
    return np.array(actions), np.array(openings), info


@pytest.mark.parametrize("task", TASK_IDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_expert_solves_the_task(make_env, task, seed):
    env = make_env(task)
    actions, openings, info = rollout(env, seed)
    assert info["is_success"], f"{task} seed {seed}: {info['subtasks']}"
    assert all(info["subtasks"].values()), "every subtask is passed on the way"
    assert len(actions) <= 200, "expert episodes stay short"
    assert all(action in env.action_space for action in actions)
    assert np.abs(np.diff(actions[:, :7], axis=0)).max() < 0.15, "joint targets jump"
    assert openings.min() > 0.05, "the fingers close on the object, not on each other"
    assert openings.min() < 0.9, "the gripper really closes"


@pytest.mark.parametrize("task", TASK_IDS)
def test_grip_pose_actions_replay_the_joint_expert(make_env, task):
    """With ``grip_pose`` the expert sends its grip-site targets and the env solves the IK the expert
    solves with joint targets: the same episode, and each pose is where the joint targets put the grip."""
    joint_env, pose_env = make_env(task), make_env(task, action_type="grip_pose")
    joint_actions, _, _ = rollout(joint_env, 0)
    pose_actions, _, info = rollout(pose_env, 0)
    assert info["is_success"] and pose_actions.shape == (len(joint_actions), 5)
    assert all(action in pose_env.action_space for action in pose_actions)
    np.testing.assert_allclose(pose_env.agent_pos(), joint_env.agent_pos(), atol=1e-3)
    ik = ArmIK(joint_env.model, rest_qpos=HOME_QPOS)
    for joints, pose in zip(joint_actions, pose_actions, strict=True):
        position, rotation = ik.site_pose(joints[:7])
        np.testing.assert_allclose(position, pose[:3], atol=1e-3)
        np.testing.assert_allclose(rotation, down_rotation(pose[3]), atol=1e-2)
    np.testing.assert_array_equal(pose_actions[:, 4], joint_actions[:, 7])


@pytest.mark.parametrize("task", TASK_IDS)
def test_every_environment_state_dim_varies_over_demos(make_env, task):
    """Mean/std normalization divides by each dim's std over the dataset: a dim that is constant up to
    contact jitter (a resting object's height) would turn sub-millimetre noise into huge inputs."""
    env = make_env(task)
    states = []
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        expert = make_expert(env)
        for _ in range(200):
            states.append(obs["environment_state"])
            obs, _, terminated, _, _ = env.step(expert(obs))
            if terminated:
                break
    std = np.std(states, axis=0)
    names = env.task_spec.env_state_names
    assert std.min() > 1e-3, f"{task}: near-constant dims {[n for n, s in zip(names, std, strict=True) if s <= 1e-3]}"


def test_the_scene_has_no_welds_or_attachments(make_env):
    for task in TASK_IDS:
        env = make_env(task)
        assert env.model.neq == 0 and env.model.nmocap == 0


def test_make_expert_accepts_a_wrapped_env():
    env = gym.make("lerobot_env_panda/StackCubes-v0", obs_type="state")
    try:
        obs, _ = env.reset(seed=0)
        action = make_expert(env)(obs)
        assert action.shape == (8,) and action.dtype == np.float32
    finally:
        env.close()


def test_make_expert_rejects_other_envs():
    env = gym.make("CartPole-v1")
    with pytest.raises(TypeError, match="`env` must be a lerobot_env_panda PandaEnv"):
        make_expert(env)


def test_ik_reaches_a_pose_and_respects_limits(make_env):
    env = make_env()
    ik = ArmIK(env.model, rest_qpos=HOME_QPOS)
    target = np.array([0.55, 0.12, 0.1])
    q = HOME_QPOS.copy()
    for _ in range(10):
        q = ik.solve(q, target, down_rotation(0.4))
    pos, rot = ik.site_pose(q)
    np.testing.assert_allclose(pos, target, atol=1e-3)
    np.testing.assert_allclose(rot, down_rotation(0.4), atol=1e-2)
    assert np.all(q >= ik.limits[:, 0]) and np.all(q <= ik.limits[:, 1])


def test_an_expert_takes_over_a_held_ring_part_way(make_env):
    """A new expert built mid-episode with the gripper command in force keeps the ring pinched and
    finishes the task from there (a pinched ring's opening reads "open", which must not be obeyed)."""
    env = make_env("RingInsertion-v0")
    obs, _ = env.reset(seed=0)
    expert = make_expert(env)
    while expert.phase != "lower":
        obs, *_ = env.step(expert(obs))
    assert env.agent_pos()[7] > 0.5, "the pinched ring holds the fingers more than half open"
    rest = phases_from(ring_insertion_phases(), "lower")
    expert = WaypointExpert(env, rest, gripper=0.0)
    for step in range(80):
        action = expert(obs)
        if step < sum(p.steps for p in rest[:-3]):
            assert action[7] < 0.5, f"step {step}: the gripper opens before the release phase"
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    assert info["is_success"], info["subtasks"]


def test_an_expert_takes_over_an_open_hand_off_the_ring(make_env):
    """The handover at the grasp (benchmarks/recovery_demos.py): from a hand coming down 3.6 cm off the
    ring with its fingers turned 15 degrees off the ring's faces, the phases from `descend` re-aim at the
    ring where it is and finish the task."""
    env = make_env("RingInsertion-v0")
    obs, _ = env.reset(seed=1)
    ring = env.privileged_state()["ring_pos"]
    expert = make_expert(env)
    yaw = expert.pose.yaw + np.pi / 12
    off = Phase("off", 30, lambda state, start: Pose(np.array([ring[0] + 0.03, ring[1] - 0.02, 0.08]), yaw), 1.0)
    wrong = WaypointExpert(env, [off])
    for _ in range(30):
        obs, *_ = env.step(wrong(obs))
    assert np.linalg.norm(env.data.site(GRIP_SITE).xpos[:2] - ring[:2]) > 0.03, "the hand is off the ring"
    expert = WaypointExpert(env, phases_from(ring_insertion_phases(), "descend"), gripper=1.0)
    for _ in range(150):
        obs, _, terminated, _, info = env.step(expert(obs))
        if terminated:
            break
    assert info["is_success"], info["subtasks"]


@pytest.mark.parametrize("seed", (0, 1, 1000))
def test_a_perturbed_expert_misses_the_hover_and_still_inserts(make_env, seed):
    """``misses``: the hover above the ring ends off the ring by up to its phase's 3 cm, and the
    phases after it correct for that, so the episode still succeeds."""
    env = make_env("RingInsertion-v0")
    obs, _ = env.reset(seed=seed)
    ring = env.privileged_state()["ring_pos"]
    expert = make_expert(env, misses=np.random.default_rng(seed))
    targets = []
    for _ in range(300):
        action = expert(obs)
        if expert.phase == "approach":
            targets.append(expert.pose.pos)
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    assert info["is_success"], info["subtasks"]
    miss = np.linalg.norm(targets[-1][:2] - ring[:2])
    assert 0.001 < miss <= 0.03 + 1e-9, f"the hover target is {miss * 1000:.1f} mm off the ring"


def test_misses_and_pauses_change_nothing_where_no_phase_has_one(make_env):
    """StackCubes' phases have no ``miss`` radius, no ``grasp_miss`` and no ``pause``: its perturbed expert,
    its grasp-miss one and the one without pauses are the plain one, action for action."""
    env = make_env("StackCubes-v0")
    plain, _, _ = rollout(env, 0)
    perturbed, _, _ = rollout(env, 0, misses=np.random.default_rng(0))
    np.testing.assert_array_equal(perturbed, plain)
    np.testing.assert_array_equal(rollout(env, 0, grasp_misses=np.random.default_rng(0))[0], plain)
    np.testing.assert_array_equal(rollout(env, 0, pauses=False)[0], plain)


@pytest.mark.parametrize("seed", (0, 3))
def test_a_grasp_miss_expert_pinches_the_ring_off_centre_and_still_inserts(make_env, seed):
    """``grasp_misses``: the descent onto the ring ends the generator's first draw (uniform within 15 mm) off
    its centre along the finger pads; the ring stays that far off the grip site while carried, and the
    placement, aimed from where it sits, still puts it on the peg."""
    env = make_env("RingInsertion-v0")
    miss = np.random.default_rng(seed).uniform(-0.015, 0.015)
    obs, _ = env.reset(seed=seed)
    expert = make_expert(env, grasp_misses=np.random.default_rng(seed))
    in_hand = []
    for _ in range(300):
        action = expert(obs)
        obs, _, terminated, _, info = env.step(action)
        if expert.phase == "carry":
            state = env.privileged_state()
            across = env.data.site("grip").xmat.reshape(3, 3)[:, 0]  # the grip's x axis, along the pads
            in_hand.append((state["grip_pos"] - state["ring_pos"]) @ across)
        if terminated:
            break
    assert info["is_success"], info["subtasks"]
    assert abs(miss) > 0.004, "the seeds are chosen for a pinch well off the plain expert's"
    np.testing.assert_allclose(np.median(in_hand), miss, atol=0.002)


@pytest.mark.parametrize("seed", (0, 1000))
def test_an_expert_without_pauses_skips_the_re_aims_and_still_inserts(make_env, seed):
    """Without pauses the ring expert leaves out its two in-place re-aims over the peg and nothing else, and
    its lower and insert moves, which re-aim at their start, still put the ring on the peg."""
    env = make_env("RingInsertion-v0")
    env.reset(seed=seed)
    names = [phase.name for phase in ring_insertion_phases()]
    kept = [phase.name for phase in make_expert(env, pauses=False).phases]
    assert kept == [name for name in names if name not in ("align", "align_low")]
    plain, _, _ = rollout(env, seed)
    actions, _, info = rollout(env, seed, pauses=False)
    assert info["is_success"], info["subtasks"]
    np.testing.assert_array_equal(actions[:96], plain[:96])  # the same pick and carry, up to the first re-aim
    assert len(actions) < len(plain) - 10, "16 steps of re-aiming are gone"

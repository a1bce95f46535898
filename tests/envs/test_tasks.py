"""Each task's success detector on constructed simulator states: success and near misses."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from lerobot_env_panda.panda_env import HOME_QPOS
from lerobot_env_panda.tasks.base import yaw_quat
from lerobot_env_panda.tasks.box_lid import CLOSED_ANGLE
from lerobot_env_panda.tasks.ring_insertion import JITTER, PEG_TOP, RING_HALF_HEIGHT, RING_SLOTS_X
from lerobot_env_panda.tasks.stack_cubes import BASE_HALF, BASE_REGION, PICK_HALF, PICK_REGION, STABLE_STEPS

IDLE = np.append(HOME_QPOS, 1.0)  # arm at home, gripper open: nothing touches the objects


def set_free_body(env, joint: str, pos, yaw: float = 0.0) -> None:
    adr = env.model.joint(joint).qposadr[0]
    env.data.qpos[adr : adr + 7] = [*pos, *yaw_quat(yaw)]
    env.data.qvel[env.model.joint(joint).dofadr[0] : env.model.joint(joint).dofadr[0] + 6] = 0.0
    mujoco.mj_forward(env.model, env.data)


def run_idle(env, steps: int) -> tuple[list[bool], dict]:
    successes, info = [], {}
    for _ in range(steps):
        _, _, terminated, _, info = env.step(IDLE)
        successes.append(terminated)
        if terminated:
            break
    return successes, info


# ----------------------------------------------------------------------------- StackCubes
def _cube_on_base(env, dx: float = 0.0, dz: float = 0.0) -> None:
    base = env.data.xpos[env.model.body("cube_base").id].copy()
    set_free_body(env, "cube_pick", [base[0] + dx, base[1], base[2] + BASE_HALF + PICK_HALF + dz])


def test_cube_offsets_in_the_environment_state_follow_the_cube(make_env):
    env = make_env("StackCubes-v0", object_offsets=True)
    env.reset(seed=0)
    names = env.task_spec.state_names(object_offsets=True)
    _cube_on_base(env, dx=0.004, dz=0.03)
    state = env._observation()["environment_state"]
    from_stacked = state[names.index("red_cube_from_stacked_x") :][:3]
    np.testing.assert_allclose(from_stacked, [0.004, 0.0, 0.03], atol=1e-6)
    grip = env.data.site_xpos[env.model.site("grip").id]
    np.testing.assert_allclose(state[names.index("red_cube_from_grip_x") :][:3], state[:3] - grip, atol=1e-6)


def test_stack_success_needs_a_stable_rest(make_env):
    env = make_env("StackCubes-v0")
    env.reset(seed=0)
    _cube_on_base(env)
    successes, info = run_idle(env, 20)
    assert successes[-1] and len(successes) >= STABLE_STEPS, "success must wait for a stable rest"
    assert info["subtasks"] == {"cube_grasped": False, "cube_stacked": True}


@pytest.mark.parametrize(
    ("dx", "dz", "why"),
    [(0.0, 0.03, "floating above"), (0.03, 0.0, "off centre"), (0.12, -BASE_HALF * 2 + 0.0, "beside")],
)
def test_stack_near_misses_are_not_on_top(make_env, dx, dz, why):
    env = make_env("StackCubes-v0")
    env.reset(seed=0)
    _cube_on_base(env, dx=dx, dz=dz)
    assert not env.task_spec.is_on_top(env.data), why


def test_stack_cube_knocked_off_is_no_success(make_env):
    env = make_env("StackCubes-v0")
    env.reset(seed=0)
    _cube_on_base(env, dx=0.03)  # overhangs by more than half its width: tips over
    successes, _ = run_idle(env, 30)
    assert not any(successes)


def test_stack_moving_cube_is_not_yet_stacked(make_env):
    env = make_env("StackCubes-v0")
    env.reset(seed=0)
    _cube_on_base(env)
    dof = env.model.joint("cube_pick").dofadr[0]
    env.data.qvel[dof] = 0.3
    assert not env.task_spec.evaluate(env.model, env.data)["cube_stacked"]


# ----------------------------------------------------------------------------- BoxLid
@pytest.mark.parametrize(
    ("angle", "closed"), [(0.0, True), (CLOSED_ANGLE - 0.02, True), (CLOSED_ANGLE + 0.05, False), (1.5, False)]
)
def test_lid_closed_threshold(make_env, angle, closed):
    env = make_env("BoxLid-v0")
    env.reset(seed=0)
    env.data.qpos[env.model.joint("lid_hinge").qposadr[0]] = angle
    mujoco.mj_forward(env.model, env.data)
    assert env.task_spec.evaluate(env.model, env.data)["lid_closed"] is closed


def test_lid_stays_open_where_left(make_env):
    env = make_env("BoxLid-v0")
    obs, _ = env.reset(seed=3)
    start = env.task_spec.lid_angle(env.data)
    successes, _ = run_idle(env, 20)
    assert not any(successes)
    assert abs(env.task_spec.lid_angle(env.data) - start) < 0.02


def test_lid_closed_by_hand_succeeds_through_step(make_env):
    env = make_env("BoxLid-v0")
    env.reset(seed=0)
    env.data.qpos[env.model.joint("lid_hinge").qposadr[0]] = 0.01
    mujoco.mj_forward(env.model, env.data)
    _, reward, terminated, _, info = env.step(IDLE)
    assert terminated and info["is_success"] and reward == 1.0
    assert info["subtasks"] == {"lid_grasped": False, "lid_closed": True}


def test_lid_hinge_has_damping_and_friction(make_env):
    env = make_env("BoxLid-v0")
    hinge = env.model.joint("lid_hinge").id
    assert env.model.dof_damping[env.model.jnt_dofadr[hinge]] > 0
    assert env.model.dof_frictionloss[env.model.jnt_dofadr[hinge]] > 0


# ----------------------------------------------------------------------------- RingInsertion
def _ring_at_peg(env, dxy: float, z: float) -> None:
    peg = env.data.xpos[env.model.body("stand_red").id]
    set_free_body(env, "ring_red", [peg[0] + dxy, peg[1], z])


def test_ring_around_the_peg_is_inserted(make_env):
    env = make_env("RingInsertion-v0")
    env.reset(seed=0)
    _ring_at_peg(env, 0.0, 0.03)
    successes, info = run_idle(env, 10)
    assert successes[-1] and info["subtasks"]["ring_inserted"]
    ring_z = env.data.xpos[env.model.body("ring_red").id][2]
    assert ring_z < 0.01 + RING_HALF_HEIGHT + 0.003, "the ring should slide down to the stand's base"


def test_ring_offsets_in_the_environment_state_follow_the_ring(make_env):
    env = make_env("RingInsertion-v0", object_offsets=True)
    env.reset(seed=0)
    names = env.task_spec.state_names(object_offsets=True)
    _ring_at_peg(env, 0.003, PEG_TOP + 0.02)
    state = env._observation()["environment_state"]
    from_peg = state[names.index("red_ring_from_peg_top_x") :][:3]
    np.testing.assert_allclose(from_peg, [0.003, 0.0, 0.02], atol=1e-6)
    grip = env.data.site_xpos[env.model.site("grip").id]
    from_grip = state[names.index("red_ring_from_grip_x") :][:3]
    np.testing.assert_allclose(from_grip, state[:3] - grip, atol=1e-6)
    assert np.linalg.norm(from_grip) > 0.05, "the hand is at home, far from the ring"


def test_fine_offsets_magnify_the_last_centimetre_and_saturate_beyond(make_env):
    env = make_env("RingInsertion-v0", object_offsets=True, fine_offsets=True)
    env.reset(seed=0)
    names = env.task_spec.state_names(object_offsets=True, fine_offsets=True)
    assert len(names) == 26 and names[20:23] == (
        "fine_red_ring_from_grip_x",
        "fine_red_ring_from_grip_y",
        "fine_red_ring_from_grip_z",
    )
    _ring_at_peg(env, 0.003, PEG_TOP + 0.02)
    state = env._observation()["environment_state"]
    fine = state[names.index("fine_red_ring_from_peg_top_x") :][:3]
    # 3 mm sideways reads 0.29 (tanh 0.3), 2 cm above reads 0.96; the 4.5 mm of clearance would read 0.42
    np.testing.assert_allclose(fine, np.tanh(np.array([0.003, 0.0, 0.02]) / 0.01), atol=1e-5)
    np.testing.assert_allclose(state[20:26], np.tanh(state[14:20] / 0.01), atol=1e-6)
    assert np.abs(state[20:23]).min() > 0.99, "the hand is at home, tens of cm from the ring: saturated"


def test_fine_offsets_without_the_offsets_are_refused(make_env):
    with pytest.raises(ValueError, match="`fine_offsets` magnifies the object offsets: it needs `object_offsets`"):
        make_env("RingInsertion-v0", fine_offsets=True)


def _swap_distractors(env) -> None:
    """Swap the green and blue rings' places, and the green and blue stands'."""
    rings = [env.data.xpos[env.model.body(f"ring_{c}").id].copy() for c in ("green", "blue")]
    set_free_body(env, "ring_green", rings[1])
    set_free_body(env, "ring_blue", rings[0])
    ids = [env.model.body(f"stand_{c}").id for c in ("green", "blue")]
    env.model.body_pos[ids] = env.model.body_pos[ids[::-1]].copy()
    mujoco.mj_forward(env.model, env.data)


def test_sorted_distractors_make_swapped_colours_the_same_observation(make_env):
    by_colour, by_position = make_env("RingInsertion-v0"), make_env("RingInsertion-v0", sort_distractors=True)
    for env in (by_colour, by_position):
        env.reset(seed=0)
    before = by_colour._observation()["environment_state"], by_position._observation()["environment_state"]
    np.testing.assert_array_equal(before[1][:6], before[0][:6])  # the red ring and stand stay first
    names = by_position.task_spec.state_names(object_offsets=False, sort_distractors=True)
    xs = [before[1][names.index(f"{obj}_pos_x")] for obj in ("near_other_ring", "far_other_ring")]
    assert xs[0] < xs[1] and sorted(xs) == sorted(before[0][[6, 8]])
    for env in (by_colour, by_position):
        _swap_distractors(env)
    after = by_colour._observation()["environment_state"], by_position._observation()["environment_state"]
    assert not np.allclose(after[0], before[0], atol=1e-3), "by colour, the swap shows"
    np.testing.assert_allclose(after[1], before[1], atol=1e-6)


def test_sorting_distractors_changes_nothing_without_them(make_env):
    plain, sorted_ = make_env("StackCubes-v0"), make_env("StackCubes-v0", sort_distractors=True)
    for env in (plain, sorted_):
        env.reset(seed=3)
    observed = [env._observation()["environment_state"] for env in (sorted_, plain)]
    np.testing.assert_array_equal(observed[0], observed[1])
    assert sorted_.task_spec.state_names(False, True) == plain.task_spec.state_names(False)


@pytest.mark.parametrize(
    ("stand", "dxy", "z", "why"),
    [
        ("stand_red", 0.0, PEG_TOP + 0.03, "above the peg top"),
        ("stand_red", 0.07, RING_HALF_HEIGHT, "on the table beside the peg"),
        ("stand_green", 0.0, 0.03, "on a distractor peg"),
    ],
)
def test_ring_near_misses(make_env, stand, dxy, z, why):
    env = make_env("RingInsertion-v0")
    env.reset(seed=0)
    peg = env.data.xpos[env.model.body(stand).id]
    set_free_body(env, "ring_red", [peg[0] + dxy, peg[1], z])
    assert not env.task_spec.ring_on_peg(env.data), why


def test_ring_dropped_off_axis_jams_or_misses(make_env):
    env = make_env("RingInsertion-v0")
    env.reset(seed=0)
    _ring_at_peg(env, 0.012, PEG_TOP + 0.01)  # edge lands on the peg top
    successes, _ = run_idle(env, 20)
    assert not any(successes)


def test_ring_layouts_shuffle_colours_over_slots_and_keep_objects_apart(make_env):
    env = make_env("RingInsertion-v0")
    red_ring_slots, red_stand_slots = set(), set()
    for seed in range(30):
        env.reset(seed=seed)
        state = env._task.environment_state(env.model, env.data)
        again = (env.reset(seed=seed), env._task.environment_state(env.model, env.data))[1]
        np.testing.assert_array_equal(state, again)
        xy = np.array(
            [
                env.data.xpos[env.model.body(f"{kind}_{c}").id][:2]
                for kind in ("ring", "stand")
                for c in ("red", "green", "blue")
            ]
        )
        gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(6)
        assert gaps.min() >= RING_SLOTS_X[1] - RING_SLOTS_X[0] - 2 * np.sqrt(2) * JITTER
        slot = lambda x: int(np.argmin(np.abs(np.array(RING_SLOTS_X) - x)))  # noqa: E731
        red_ring_slots.add(slot(xy[0, 0]))
        red_stand_slots.add(slot(xy[3, 0]))
    assert red_ring_slots == red_stand_slots == {0, 1, 2}


def test_cubes_stay_in_their_regions(make_env):
    env = make_env("StackCubes-v0")
    for seed in range(30):
        env.reset(seed=seed)
        for body, ((x0, x1), (y0, y1)) in (("cube_pick", PICK_REGION), ("cube_base", BASE_REGION)):
            x, y = env.data.xpos[env.model.body(body).id][:2]
            assert x0 - 1e-3 <= x <= x1 + 1e-3 and y0 - 1e-3 <= y <= y1 + 1e-3, (seed, body, x, y)

"""warp_copies.py: a demo moved to another layout against the expert's own demo there, and what the copies write."""

import numpy as np
import pytest
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from tests.benchmarks.conftest import RING_SEED, write_ring_demos


def names() -> list[str]:
    from lerobot_env_panda.tasks.ring_insertion import RingInsertion

    return list(RingInsertion.state_names(object_offsets=True))


def as_episode(frames: list[dict]) -> dict[str, np.ndarray]:
    return {k: np.array([f[k] for f in frames], dtype=np.float32) for k in (OBS_STATE, ACTION, OBS_ENV_STATE)}


@pytest.fixture(scope="module")
def warp():
    from warp_copies import Warp

    return Warp(names())


def test_a_demo_moved_to_a_layout_is_close_to_the_experts_demo_there(ring_expert_frames, warp):
    from warp_check import expert_demo, grip_mm, yaw_off_deg
    from warp_copies import Move

    move = Move(ring=np.array([0.01, -0.008]), yaw=float(np.deg2rad(6)), stand=np.array([-0.012, 0.01]))
    demo, there = as_episode(ring_expert_frames), expert_demo(RING_SEED, move)
    copy, miss = warp(demo, move)
    assert miss < 1e-4 and len(there[ACTION]) == len(demo[ACTION])  # the expert's phases last as long anywhere
    # the joint targets put the hand where the expert's put it, frame by frame, where the demo's are 1 cm off
    assert grip_mm(warp, copy[ACTION], there[ACTION]).max() < 1.5
    assert np.median(grip_mm(warp, demo[ACTION], there[ACTION])) > 10
    assert yaw_off_deg(warp, copy[ACTION], there[ACTION]).max() < 0.5  # and turn the hand with the ring
    assert yaw_off_deg(warp, demo[ACTION], there[ACTION])[60] == pytest.approx(6, abs=0.5)  # at the pinch
    # the recorded joints too, but for the arm's lag in the fast moves (kept as recorded, not simulated)
    state_mm = grip_mm(warp, copy[OBS_STATE], there[OBS_STATE])
    assert np.median(state_mm) < 1.0 and np.mean(state_mm < 2) > 0.6
    np.testing.assert_array_equal(copy[ACTION][:, 7], demo[ACTION][:, 7])  # the gripper as recorded
    # the red ring (before the pick and after the release), the red stand and the offsets follow
    n = names()
    for name in ("red_ring_pos_x", "red_ring_pos_y", "red_stand_pos_x", "red_stand_pos_y", "red_ring_from_peg_top_x"):
        i = n.index(name)
        for frame in (0, -1):
            assert copy[OBS_ENV_STATE][frame, i] == pytest.approx(there[OBS_ENV_STATE][frame, i], abs=1.5e-3), name
    yaw = n.index("red_ring_yaw")
    assert copy[OBS_ENV_STATE][0, yaw] == pytest.approx(there[OBS_ENV_STATE][0, yaw], abs=1e-4)
    g = n.index("red_ring_from_grip_x")
    grip_moves = [np.array([warp.ik.site_pose(q[:7])[0] for q in e[OBS_STATE]]) for e in (copy, demo)]
    ring_moves = copy[OBS_ENV_STATE][:, :3] - demo[OBS_ENV_STATE][:, :3]
    np.testing.assert_allclose(  # the ring's offset from the grip site moves as the two did
        copy[OBS_ENV_STATE][:, g : g + 3] - demo[OBS_ENV_STATE][:, g : g + 3],
        ring_moves - (grip_moves[0] - grip_moves[1]),
        atol=1e-5,
    )
    np.testing.assert_array_equal(copy[OBS_ENV_STATE][:, 6:14], demo[OBS_ENV_STATE][:, 6:14])  # distractors kept


def test_drawn_layouts_stay_in_the_tasks_ranges(ring_expert_frames):
    from lerobot_env_panda.tasks.ring_insertion import JITTER, RING_ROW_Y, RING_SLOTS_X, STAND_ROW_Y
    from warp_copies import PERIOD, draw_move

    state = as_episode(ring_expert_frames)[OBS_ENV_STATE]
    n = names()
    ring, stand = state[0, n.index("red_ring_pos_x") :][:2], state[0, n.index("red_stand_pos_x") :][:2]
    moves = [draw_move(state, n, np.random.default_rng(seed)) for seed in range(50)]
    for xy, row, key in ((ring, RING_ROW_Y, "ring"), (stand, STAND_ROW_Y, "stand")):
        new = np.array([xy + getattr(m, key) for m in moves])
        slot = RING_SLOTS_X[int(np.argmin(np.abs(np.asarray(RING_SLOTS_X) - xy[0])))]
        assert np.abs(new - [slot, row]).max() <= JITTER + 1e-6  # the slot it had, jittered as the task does
        assert np.ptp(new, axis=0).min() > JITTER  # and spread over it
    yaws = np.array([state[0, n.index("red_ring_yaw")] + m.yaw for m in moves])
    assert yaws.min() >= -PERIOD / 2 and yaws.max() < PERIOD / 2 and np.ptp(yaws) > PERIOD / 2


def test_write_warp_copies_keeps_the_demos_and_adds_moved_ones(ring_expert_frames, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from warp_copies import write_warp_copies

    demos = write_ring_demos(tmp_path / "demos", [ring_expert_frames])
    stats = write_warp_copies(demos, tmp_path / "out", copies=2, seed=1)
    assert stats["episodes"] == 3 and stats["ik_miss_mm_max"] < 1.0
    assert not (tmp_path / "out.partial").exists()
    table = LeRobotDataset("local/out", root=tmp_path / "out").hf_dataset.with_format("numpy")
    episode, state = np.asarray(table["episode_index"]), np.asarray(table[OBS_ENV_STATE])
    demo = as_episode(ring_expert_frames)[OBS_ENV_STATE]
    np.testing.assert_allclose(state[episode == 0], demo, atol=1e-7)  # the demo first, as recorded
    firsts = [state[episode == e][0, :2] for e in range(3)]
    assert min(np.linalg.norm(a - b) for a, b in [(firsts[0], firsts[1]), (firsts[1], firsts[2])]) > 1e-3
    with pytest.raises(SystemExit, match="at least 1"):
        write_warp_copies(demos, tmp_path / "none", copies=0)
    assert not (tmp_path / "none").exists() and not (tmp_path / "none.partial").exists()

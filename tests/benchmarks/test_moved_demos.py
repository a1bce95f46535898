"""lerobot_env_panda.moved_demos: a demo moved to another layout against the expert's own demo there, and the copies."""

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
    from lerobot_env_panda.moved_demos import Warp

    return Warp(names())


def test_a_demo_moved_to_a_layout_is_close_to_the_experts_demo_there(ring_expert_frames, warp):
    from lerobot_env_panda.moved_demos import Move
    from warp_check import expert_demo, grip_mm, yaw_off_deg

    move = Move(pick=np.array([0.01, -0.008]), yaw=float(np.deg2rad(6)), goal=np.array([-0.012, 0.01]))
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
    from lerobot_env_panda.moved_demos import LAYOUTS, draw_move
    from lerobot_env_panda.tasks.ring_insertion import JITTER, RING_ROW_Y, RING_SLOTS_X, STAND_ROW_Y

    state = as_episode(ring_expert_frames)[OBS_ENV_STATE]
    n = names()
    ring, stand = state[0, n.index("red_ring_pos_x") :][:2], state[0, n.index("red_stand_pos_x") :][:2]
    moves = [draw_move(state, n, np.random.default_rng(seed)) for seed in range(50)]
    for xy, row, key in ((ring, RING_ROW_Y, "pick"), (stand, STAND_ROW_Y, "goal")):
        new = np.array([xy + getattr(m, key) for m in moves])
        slot = RING_SLOTS_X[int(np.argmin(np.abs(np.asarray(RING_SLOTS_X) - xy[0])))]
        assert np.abs(new - [slot, row]).max() <= JITTER + 1e-6  # the slot it had, jittered as the task does
        assert np.ptp(new, axis=0).min() > JITTER  # and spread over it
    period = LAYOUTS["RingInsertion-v0"].period
    yaws = np.array([state[0, n.index("red_ring_yaw")] + m.yaw for m in moves])
    assert yaws.min() >= -period / 2 and yaws.max() < period / 2 and np.ptp(yaws) > period / 2
    assert all(m.goal_yaw is None for m in moves)  # the stand has no yaw: the hand keeps the ring's turn


def test_write_moved_copies_keeps_the_demos_and_adds_moved_ones(ring_expert_frames, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot_env_panda.moved_demos import write_moved_copies

    demos = write_ring_demos(tmp_path / "demos", [ring_expert_frames])
    stats = write_moved_copies(demos, tmp_path / "out", copies=2, seed=1)
    assert stats["episodes"] == 3 and stats["ik_miss_mm_max"] < 1.0
    assert not (tmp_path / "out.partial").exists()
    table = LeRobotDataset("local/out", root=tmp_path / "out").hf_dataset.with_format("numpy")
    episode, state = np.asarray(table["episode_index"]), np.asarray(table[OBS_ENV_STATE])
    demo = as_episode(ring_expert_frames)[OBS_ENV_STATE]
    np.testing.assert_allclose(state[episode == 0], demo, atol=1e-7)  # the demo first, as recorded
    firsts = [state[episode == e][0, :2] for e in range(3)]
    assert min(np.linalg.norm(a - b) for a, b in [(firsts[0], firsts[1]), (firsts[1], firsts[2])]) > 1e-3
    with pytest.raises(ValueError, match="at least 1"):
        write_moved_copies(demos, tmp_path / "none", copies=0)
    assert not (tmp_path / "none").exists() and not (tmp_path / "none.partial").exists()


def test_a_layout_the_check_refuses_is_redrawn_and_none_accepted_is_an_error(ring_expert_frames):
    from lerobot_env_panda.moved_demos import DRAWS, moved_copies

    episodes = [as_episode(ring_expert_frames)]
    plain = list(moved_copies(episodes, names(), copies=2, seed=5))
    calls = []

    def every_other(index, move, copy):
        calls.append(index)
        return len(calls) % 2 == 0

    (_, move, copy, _, draws), _ = moved_copies(episodes, names(), copies=2, seed=5, accept=every_other)
    assert draws == 2  # the first layout refused, the second drawn is the one kept
    np.testing.assert_array_equal(move.pick, plain[1][1].pick)
    np.testing.assert_array_equal(copy[ACTION], plain[1][2][ACTION])
    with pytest.raises(ValueError, match=f"none of {DRAWS} layouts .* plays out in the simulator"):
        next(moved_copies(episodes, names(), copies=1, accept=lambda *_: False))


STACK_SEED = 2  # a StackCubes layout the expert completes


@pytest.fixture(scope="module")
def stack_demo() -> dict[str, np.ndarray]:
    """The expert's StackCubes episode on layout STACK_SEED, with the object offsets."""
    from warp_check import expert_demo

    return expert_demo(STACK_SEED, task_name="StackCubes-v0")


def stack_names() -> list[str]:
    from lerobot_env_panda.tasks.stack_cubes import StackCubes

    return list(StackCubes.state_names(object_offsets=True))


def test_a_stackcubes_demo_moved_is_close_to_the_experts_there_and_turns_to_the_green_cube(stack_demo):
    from lerobot_env_panda.moved_demos import Move, Warp
    from warp_check import expert_demo, grip_mm, yaw_off_deg

    warp = Warp(stack_names())
    yaw, goal_yaw = np.deg2rad(6), np.deg2rad(-8)
    move = Move(pick=np.array([0.02, -0.015]), yaw=float(yaw), goal=np.array([-0.015, 0.02]), goal_yaw=float(goal_yaw))
    there = expert_demo(STACK_SEED, move, "StackCubes-v0")
    copy, miss = warp(stack_demo, move)
    assert miss < 1e-4 and len(there[ACTION]) == len(stack_demo[ACTION])
    assert grip_mm(warp, copy[ACTION], there[ACTION]).max() < 1.0
    assert np.median(grip_mm(warp, stack_demo[ACTION], there[ACTION])) > 10
    # the hand turns with the red cube at the grasp, then to the green cube's yaw over it, as the expert does
    assert yaw_off_deg(warp, copy[ACTION], there[ACTION]).max() < 0.5
    unmoved = yaw_off_deg(warp, stack_demo[ACTION], there[ACTION])
    closed = np.flatnonzero(stack_demo[ACTION][:, 7] < 0.5)
    assert unmoved[closed[0]] == pytest.approx(6, abs=0.5) and unmoved[closed[-1]] == pytest.approx(8, abs=0.5)
    state_mm = grip_mm(warp, copy[OBS_STATE], there[OBS_STATE])
    assert np.median(state_mm) < 1.0 and np.mean(state_mm < 2) > 0.6
    np.testing.assert_array_equal(copy[ACTION][:, 7], stack_demo[ACTION][:, 7])
    # every entry of environment_state, the offsets included, as the expert's there: before, while carried, after
    for i, name in enumerate(stack_names()):
        tolerance = 5e-3 if name.endswith("yaw") else 1.5e-3  # rad, m
        for frame in (0, closed[0] + 10, -1):
            assert copy[OBS_ENV_STATE][frame, i] == pytest.approx(there[OBS_ENV_STATE][frame, i], abs=tolerance), (
                name,
                frame,
            )


def test_stackcubes_layouts_are_drawn_in_the_cubes_squares(stack_demo):
    from lerobot_env_panda.moved_demos import draw_move
    from lerobot_env_panda.tasks.stack_cubes import BASE_REGION, MAX_YAW, PICK_REGION

    state, n = stack_demo[OBS_ENV_STATE], stack_names()
    moves = [draw_move(state, n, np.random.default_rng(seed)) for seed in range(50)]
    for obj, key, region in (("red_cube", "pick", PICK_REGION), ("green_cube", "goal", BASE_REGION)):
        new = np.array([state[0, n.index(f"{obj}_pos_x") :][:2] + getattr(m, key) for m in moves])
        for axis, (low, high) in enumerate(region):
            assert low - 1e-6 <= new[:, axis].min() and new[:, axis].max() <= high + 1e-6
            assert np.ptp(new[:, axis]) > (high - low) / 2  # spread over the square
        turns = np.array([getattr(m, "yaw" if key == "pick" else "goal_yaw") for m in moves])
        yaws = state[0, n.index(f"{obj}_yaw")] + turns
        assert np.abs(yaws).max() <= MAX_YAW + 1e-6 and np.ptp(yaws) > MAX_YAW


def test_demos_of_another_task_are_refused_by_name():
    from lerobot_env_panda.moved_demos import layout_of
    from lerobot_env_panda.tasks.box_lid import BoxLid
    from lerobot_env_panda.tasks.ring_insertion import RingInsertion

    with pytest.raises(ValueError, match="neither RingInsertion's nor StackCubes'"):
        layout_of(list(BoxLid.state_names(object_offsets=True)))
    with pytest.raises(ValueError, match="by position: only demos recorded without --sort-distractors"):
        layout_of(list(RingInsertion.state_names(object_offsets=True, sort_distractors=True)))


def test_an_interrupted_write_leaves_no_dataset_and_a_rerun_writes_it_whole(ring_expert_frames, tmp_path, monkeypatch):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot_env_panda.moved_demos import write_moved_copies

    demos = write_ring_demos(tmp_path / "demos", [ring_expert_frames])
    save, saved = LeRobotDataset.save_episode, []

    def save_then_stop(self, *args, **kwargs):  # Ctrl-C after the second episode is on disk
        save(self, *args, **kwargs)
        saved.append(1)
        if len(saved) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(LeRobotDataset, "save_episode", save_then_stop)
    with pytest.raises(KeyboardInterrupt):
        write_moved_copies(demos, tmp_path / "out", copies=2, seed=1)
    assert not (tmp_path / "out").exists() and (tmp_path / "out.partial").exists()  # no half dataset where looked for
    monkeypatch.setattr(LeRobotDataset, "save_episode", save)
    assert write_moved_copies(demos, tmp_path / "out", copies=2, seed=1)["episodes"] == 3
    assert not (tmp_path / "out.partial").exists()
    assert LeRobotDataset("local/out", root=tmp_path / "out").meta.total_episodes == 3

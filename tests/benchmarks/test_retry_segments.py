"""retry_segments.py: the expert's way off the peg's top, from a ring it set there off the axis."""

import numpy as np
import pytest

from tests.benchmarks.conftest import write_ring_demos


@pytest.fixture(scope="module")
def env():
    from lerobot_env_panda.panda_env import PandaEnv

    env = PandaEnv("RingInsertion-v0", obs_type="state", render_mode=None, object_offsets=True)
    yield env
    env.close()


def column(frames: list[dict], name: str) -> np.ndarray:
    from lerobot_env_panda.tasks import TASKS

    names = TASKS["RingInsertion-v0"].state_names(True)
    return np.array([f["observation.environment_state"][names.index(name)] for f in frames])


def test_the_segment_starts_with_the_ring_on_the_peg_top_off_the_axis_and_ends_inserted(env):
    from lerobot_env_panda.tasks.ring_insertion import PEG_TOP, RING_HALF_HEIGHT
    from retry_segments import retry_episode

    run = retry_episode(env, seed=0, retry=0, offset_mm=(10.0, 10.0))
    assert run["on_top"] and run["success"] and run["offset_mm"] == 10.0
    frames = run["frames"]
    off_axis = 1000 * np.hypot(column(frames, "red_ring_from_peg_top_x"), column(frames, "red_ring_from_peg_top_y"))
    bottom = column(frames, "red_ring_pos_z") - RING_HALF_HEIGHT - PEG_TOP
    assert 7.0 < off_axis[0] < 13.0  # set down about 10 mm off the axis, past the 4.5 mm clearance
    assert abs(bottom[0]) < 0.003  # resting on the top, not around the peg
    assert bottom.max() > 0.01  # lifted clear before the re-centred descent
    assert off_axis[-1] < 4.5 and bottom[-1] < -0.005  # and inserted: around the peg, below its top


def test_an_unstick_lift_moves_the_ring_up_from_the_first_frames(env):
    from lerobot_env_panda.tasks.ring_insertion import PEG_TOP, RING_HALF_HEIGHT
    from retry_segments import retry_episode, retry_phases

    assert retry_phases(np.zeros(2), unstick_mm=20.0)[1] == "unstick" and retry_phases(np.zeros(2))[1] == "lower"
    plain, quick = (retry_episode(env, 0, 0, (10.0, 10.0), unstick_mm=mm)["frames"] for mm in (0.0, 20.0))
    rise = [1000 * (column(f, "red_ring_pos_z")[4] - RING_HALF_HEIGHT - PEG_TOP) for f in (plain, quick)]
    assert rise[0] < 1.0 < 3.0 < rise[1]  # four frames in: still on the top, or already well clear of it


def test_a_ring_that_goes_on_at_the_press_is_not_kept(env):
    from retry_segments import retry_episode

    run = retry_episode(env, seed=0, retry=0, offset_mm=(1.0, 1.0))  # within the clearance: no retry to show
    assert not run["on_top"] and run["frames"] == []


def test_the_segments_join_the_demos_and_a_written_root_is_kept(tmp_path, env, ring_expert_frames):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from retry_segments import retry_episode, write_retry_segments

    write_ring_demos(tmp_path / "demos", [ring_expert_frames])
    summary = write_retry_segments(tmp_path / "demos", tmp_path / "out", [0], retries=1, offset_mm=(10.0, 10.0))
    assert summary["kept"] == summary["on_top"] == summary["attempts"] == 1 and summary["episodes"] == 2
    out = LeRobotDataset("local/out", root=tmp_path / "out").hf_dataset.with_format("numpy")
    episode = np.asarray(out["episode_index"])
    expected = retry_episode(env, seed=0, retry=0, offset_mm=(10.0, 10.0))["frames"]  # deterministic: the same
    np.testing.assert_array_equal(np.asarray(out["action"])[episode == 1], np.stack([f["action"] for f in expected]))
    assert (episode == 0).sum() == len(ring_expert_frames)
    with pytest.raises(SystemExit, match="not overwritten"):
        write_retry_segments(tmp_path / "demos", tmp_path / "out", [0], retries=1, offset_mm=(10.0, 10.0))


@pytest.mark.parametrize(
    ("path", "retried"),
    [
        ([(9.0, 30.0), (9.5, 0.5), (9.4, 0.2), (6.0, 8.0), (2.0, -5.0)], True),  # on the top, lifted, inserted
        ([(9.0, 30.0), (9.5, 0.5), (9.4, 0.2), (9.4, 3.0)], False),  # on the top, never lifted clear
        ([(3.0, 30.0), (3.0, 0.5), (3.0, -10.0)], False),  # within the clearance: it went straight on
        ([(2.0, 30.0), (60.0, 0.5), (60.0, 9.0)], False),  # level with the top but far from the peg
    ],
)
def test_a_retry_is_a_ring_lifted_clear_of_the_top_it_sat_on(path, retried):
    from retry_segments import lifted_off_top

    assert lifted_off_top({"held_path": path}) is retried


def test_a_file_that_is_not_a_ring_failures_result_is_refused_by_name(tmp_path):
    from retry_segments import retries_in

    other = tmp_path / "cpu.json"
    other.write_text('{"runs": []}')
    with pytest.raises(SystemExit, match="cpu.json is not a ring_failures.py results file"):
        retries_in(other)

"""pinch_segments.py: the demos whole, then the other demos from their first closed-gripper frame as recorded."""

import gymnasium as gym
import numpy as np
import pytest

from tests.benchmarks.conftest import RING_SEED, write_ring_demos

KEYS = ("observation.state", "observation.environment_state", "action")


@pytest.fixture(scope="module")
def missed() -> list[dict]:
    """The grasp-miss expert's frames on layout RING_SEED (it pinches 14 mm off the ring's centre there)."""
    from lerobot_env_panda.record import rollout

    env = gym.make("lerobot_env_panda/RingInsertion-v0", obs_type="state", object_offsets=True)
    try:
        frames, success = rollout(env.unwrapped, RING_SEED, 400, grasp_misses=True)
    finally:
        env.close()
    assert success
    return frames


@pytest.mark.parametrize("start", ("pinch", "lift"))
def test_the_other_demos_join_from_the_pinch_or_the_lift_on(tmp_path, ring_expert_frames, missed, start):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from pinch_segments import write_pinch_segments

    write_ring_demos(tmp_path / "demos", [ring_expert_frames])
    write_ring_demos(tmp_path / "other", [missed])
    summary = write_pinch_segments(tmp_path / "demos", tmp_path / "out", other=tmp_path / "other", start=start)
    out = LeRobotDataset("local/out", root=tmp_path / "out").hf_dataset.with_format("numpy")
    episode = np.asarray(out["episode_index"])
    commands = np.array([f["action"][-1] for f in missed])
    ring_z = np.array([f["observation.environment_state"][2] for f in missed])
    closing = int(np.flatnonzero(commands < 0.5)[0])
    assert 0 < commands[closing - 1] - commands[closing] < 1 and commands[: closing - 1].min() > 0.5  # mid-ramp
    lifted = int(np.flatnonzero(ring_z > 0.02)[0])
    assert commands[lifted - 5 : lifted].max() == 0 and ring_z[:lifted].max() < 0.02  # closed, then lifted
    start = closing if start == "pinch" else lifted
    assert summary["episodes"] == 2 and summary["frames"] == len(ring_expert_frames) + len(missed) - start
    for key in KEYS:
        np.testing.assert_array_equal(np.asarray(out[key])[episode == 0], [f[key] for f in ring_expert_frames])
        np.testing.assert_array_equal(np.asarray(out[key])[episode == 1], [f[key] for f in missed[start:]])


def test_a_demo_that_never_closes_the_gripper_is_refused_before_writing(tmp_path, ring_expert_frames):
    from pinch_segments import write_pinch_segments

    write_ring_demos(tmp_path / "demos", [ring_expert_frames])
    write_ring_demos(tmp_path / "open", [ring_expert_frames[:30]])  # cut before the pinch
    with pytest.raises(SystemExit, match="never reaches its pinch"):
        write_pinch_segments(tmp_path / "demos", tmp_path / "none", other=tmp_path / "open")
    with pytest.raises(SystemExit, match="start at one of"):
        write_pinch_segments(tmp_path / "demos", tmp_path / "none", other=tmp_path / "open", start="grasp")
    assert not (tmp_path / "none").exists() and not (tmp_path / "none.partial").exists()


def test_in_hand_tells_the_off_centre_pinch_from_the_plain_one(tmp_path, ring_expert_frames, missed):
    from pinch_segments import in_hand_mm

    plain = in_hand_mm(write_ring_demos(tmp_path / "plain", [ring_expert_frames]))
    off = in_hand_mm(write_ring_demos(tmp_path / "off", [missed]))
    assert plain["frames"] > 30 and off["frames"] > 30  # the carry, lifted
    assert plain["max"] < 6.5, "the plain expert's ring sits within 6 mm of the grip site"
    assert off["median"] > plain["median"] + 8, "the grasp-miss expert's sits about its 14 mm miss off"

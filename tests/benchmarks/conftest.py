"""Fixtures of the benchmark-script tests: one RingInsertion demo by the scripted expert, on disk."""

import sys
from pathlib import Path

import gymnasium as gym
import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other

RING_SEED = 3  # a RingInsertion layout the expert completes


@pytest.fixture(scope="session")
def ring_expert_frames() -> list[dict]:
    """The expert's frames on layout RING_SEED, with the object offsets (it succeeds: checked here)."""
    from lerobot_env_panda.record import rollout

    env = gym.make("lerobot_env_panda/RingInsertion-v0", obs_type="state", object_offsets=True)
    try:
        frames, success = rollout(env.unwrapped, RING_SEED, 400)
    finally:
        env.close()
    assert success
    return frames


def write_ring_demos(root: Path, episodes: list[list[dict]]) -> Path:
    """A RingInsertion state dataset (with offsets) of these episodes' frames, as the recorder writes it."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot_env_panda.panda_env import CONTROL_HZ
    from lerobot_env_panda.record import ROBOT_TYPE, dataset_features

    demos = LeRobotDataset.create(
        "local/demos",
        fps=CONTROL_HZ,
        features=dataset_features("RingInsertion-v0", "state", 0, 0, object_offsets=True),
        root=root,
        robot_type=ROBOT_TYPE,
        use_videos=False,
    )
    for frames in episodes:
        for frame in frames:
            demos.add_frame(dict(frame))  # add_frame pops the task: the fixture is shared
        demos.save_episode()
    demos.finalize()
    return root

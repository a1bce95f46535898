"""placing_copies.py: which frames count as placing, and that the copies are those frames as recorded."""

import numpy as np
import pytest

from tests.benchmarks.conftest import write_ring_demos

NAMES = ["red_ring_pos_x", "red_ring_pos_y", "red_ring_pos_z", "red_stand_pos_x", "red_stand_pos_y"]


def test_placing_is_lifted_and_near_the_targets_axis():
    from fit_error import placing_mask

    state = np.array(
        [
            [0.40, 0.10, 0.00, 0.50, 0.30],  # on the table, far
            [0.48, 0.28, 0.10, 0.50, 0.30],  # lifted, 2.8 cm from the axis
            [0.46, 0.30, 0.10, 0.50, 0.30],  # lifted, 4 cm away
            [0.50, 0.30, 0.01, 0.50, 0.30],  # on the axis, 1 cm up only
        ]
    )
    np.testing.assert_array_equal(placing_mask("RingInsertion-v0", NAMES, state), [False, True, False, False])
    assert not placing_mask("BoxLid-v0", NAMES, state).any()  # nothing is placed there


def test_copies_are_the_recorded_placing_segments(tmp_path, ring_expert_frames):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from placing_copies import write_placing_copies

    frames = ring_expert_frames
    short = frames[:40]  # an episode cut before the ring reaches its peg
    write_ring_demos(tmp_path / "demos", [frames])
    summary = write_placing_copies("RingInsertion-v0", tmp_path / "demos", tmp_path / "copies", copies=2)
    out = LeRobotDataset("local/copies", root=tmp_path / "copies").hf_dataset.with_format("numpy")
    episode = np.asarray(out["episode_index"])
    start = len(frames) - int(summary["placing_frames_per_demo"])
    assert summary["episodes"] == 3 and summary["frames"] == len(frames) + 2 * (len(frames) - start)
    assert 0.4 * len(frames) < start < 0.9 * len(frames)  # the placement is the episode's last part
    for key in ("observation.state", "observation.environment_state", "action"):
        recorded = np.array([f[key] for f in frames])
        np.testing.assert_array_equal(np.asarray(out[key])[episode == 0], recorded)
        for copy in (1, 2):
            np.testing.assert_array_equal(np.asarray(out[key])[episode == copy], recorded[start:])
    env_state = np.array([f["observation.environment_state"] for f in frames])
    ring, stand = env_state[:, :3], env_state[:, 4:6]
    near = np.linalg.norm(ring[:, :2] - stand, axis=1) < 0.03
    assert near[start] and not (near[:start] & (ring[:start, 2] > ring[:, 2].min() + 0.02)).any()

    write_ring_demos(tmp_path / "short", [short])
    with pytest.raises(SystemExit, match="never places"):
        write_placing_copies("RingInsertion-v0", tmp_path / "short", tmp_path / "none", copies=2)
    with pytest.raises(SystemExit, match="must be at least"):
        write_placing_copies("RingInsertion-v0", tmp_path / "demos", tmp_path / "none", copies=0)
    with pytest.raises(SystemExit, match="placing phase"):
        write_placing_copies("BoxLid-v0", tmp_path / "demos", tmp_path / "none", copies=2)
    assert not (tmp_path / "none").exists() and not (tmp_path / "none.partial").exists()

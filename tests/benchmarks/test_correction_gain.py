"""correction_gain.py's moved observations and its two measures, on the expert's own placing frames."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from .conftest import write_ring_demos

CHUNK = 20


@pytest.fixture(scope="module")
def placing_frames(tmp_path_factory, ring_expert_frames):
    """(dataset, placing frames with CHUNK recorded actions, ArmIK) of the expert's demo."""
    from correction_gain import TASK, placing
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot_env_panda.kinematics import ArmIK

    root = write_ring_demos(tmp_path_factory.mktemp("gain") / "demos", [ring_expert_frames])
    ds = LeRobotDataset("local/demos", root=root, delta_timestamps={ACTION: [t / ds_fps(root) for t in range(CHUNK)]})
    frames = [ds[i] for i in range(0, len(ds), 3)]
    frames = [f for f, near in zip(frames, placing(TASK, ds, frames), strict=True) if near]
    assert len(frames) > 5
    env = gym.make(f"lerobot_env_panda/{TASK}", task=TASK, obs_type="state")
    return ds, frames, ArmIK(env.unwrapped.model, rest_qpos=np.zeros(7))


def ds_fps(root) -> int:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    return LeRobotDatasetMetadata("local/demos", root=root).fps


def stacked(frames: list[dict]) -> dict:
    return {k: torch.stack([f[k] for f in frames]) for k in (OBS_STATE, OBS_ENV_STATE)}


def test_the_move_carries_hand_and_ring_and_keeps_the_aim_point(placing_frames):
    from correction_gain import aim_points, moved_observations

    ds, frames, ik = placing_frames
    names = list(ds.features[OBS_ENV_STATE]["names"])
    observations = stacked(frames)
    move = np.array([0.01, -0.004])
    moved, miss = moved_observations(observations, names, ik, move)
    assert miss < 1e-4
    for before, after in zip(observations[OBS_STATE].double(), moved[OBS_STATE].double(), strict=True):
        shift = ik.site_pose(after[:7].numpy())[0] - ik.site_pose(before[:7].numpy())[0]
        np.testing.assert_allclose(shift, [*move, 0.0], atol=1e-4)
        assert after[7] == before[7]  # the gripper stays
    change = (moved[OBS_ENV_STATE] - observations[OBS_ENV_STATE]).double().numpy()
    for i, name in enumerate(names):
        axis = "xy".find(name[-1]) if name.startswith(("red_ring_pos_", "red_ring_from_peg_top_")) else -1
        np.testing.assert_allclose(change[:, i], move[axis] if axis >= 0 else 0.0, atol=1e-6, err_msg=name)
    np.testing.assert_allclose(aim_points(moved, names, ik), aim_points(observations, names, ik), atol=2e-4)


def test_follow_is_one_for_holding_the_state_and_zero_for_the_expert_chunk(monkeypatch, placing_frames):
    import correction_gain

    ds, frames, ik = placing_frames
    recorded = torch.stack([f[ACTION] for f in frames])

    def predictor(predict):
        return lambda checkpoint, ds, frames: (stacked(frames), predict)

    monkeypatch.setattr(correction_gain, "open_loop_predictor", predictor(lambda b: recorded))
    expert = correction_gain.follow("unused", ds, frames, ik, 0.01)
    np.testing.assert_allclose(expert["mean"], 0.0, atol=1e-9)
    np.testing.assert_allclose(expert["moved_aim_error_mm"], expert["aim_error_mm"], atol=1e-9)
    assert expert["aim_error_mm"] == pytest.approx(correction_gain.expert_aim_error_mm(ds, frames, ik))
    assert max(expert["aim_error_mm"][-5:]) < 3.0  # the expert's targets put the ring over the axis
    np.testing.assert_allclose(expert["joint_bias_mrad"], 0.0, atol=1e-9)
    assert np.linalg.norm(expert["aim_bias_mm"]) < 3.0
    assert expert["layout_mean_mm"] == pytest.approx(np.linalg.norm(expert["aim_bias_mm"]))  # one layout

    # Targets 6 mrad off on the base joint: every frame's aim swings the same way, by about the reach.
    swung = recorded.clone()
    swung[..., 0] += 0.006
    monkeypatch.setattr(correction_gain, "open_loop_predictor", predictor(lambda b: swung))
    off = correction_gain.follow("unused", ds, frames, ik, 0.01)
    np.testing.assert_allclose(off["joint_bias_mrad"], [6, 0, 0, 0, 0, 0, 0], atol=1e-3)
    assert 2.0 < np.linalg.norm(np.subtract(off["aim_bias_mm"], expert["aim_bias_mm"])) < 6.0
    assert off["within_layout_mm"] < 1.0 + expert["within_layout_mm"]

    hold = predictor(lambda b: b[OBS_STATE][:, None].repeat(1, CHUNK, 1))
    monkeypatch.setattr(correction_gain, "open_loop_predictor", hold)
    held = correction_gain.follow("unused", ds, frames, ik, 0.01)
    np.testing.assert_allclose(held["mean"], 1.0, atol=0.01)
    assert held["p10"][0] > 0.98

"""``lerobot-panda-move-demos``: the demos plus moved copies as a LeRobotDataset, and refusals that keep data."""

from __future__ import annotations

import json

import numpy as np
import pytest
from lerobot_env_panda.tasks import TASKS
from lerobot_env_panda.tasks.stack_cubes import BASE_REGION, PICK_REGION

from tests.envs.helpers import VENV_BIN, run_cli

RECORD, MOVE = str(VENV_BIN / "lerobot-panda-record"), str(VENV_BIN / "lerobot-panda-move-demos")


def record(root, task: str, episodes: int, obs_type: str = "state") -> None:
    args = ["--task", task, "--episodes", str(episodes), "--repo-id", "local/demos", "--root", str(root)]
    run_cli(
        [RECORD, *args, "--obs-type", obs_type, "--width", "32", "--height", "32", "--object-offsets", "--seed", "20"]
    )


def columns(root) -> dict[str, np.ndarray]:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/x", root=root)
    table = ds.hf_dataset.with_format("numpy")
    keys = ("episode_index", "observation.state", "observation.environment_state", "action")
    return {"tasks": list(ds.meta.tasks.index), **{k: np.asarray(table[k]) for k in keys}}


@pytest.fixture(scope="module")
def stack_demos(tmp_path_factory):
    root = tmp_path_factory.mktemp("move") / "demos"
    record(root, "StackCubes-v0", episodes=2)
    return root


def test_the_copies_follow_the_demos_moved_to_new_cube_layouts(stack_demos, tmp_path):
    out = tmp_path / "moved"
    report = json.loads(run_cli([MOVE, "--demos", str(stack_demos), "--out", str(out), "--copies", "2"]).stdout)
    assert report["episodes"] == 6 and report["ik_miss_mm_max"] < 1.0
    demos, moved = columns(stack_demos), columns(out)
    assert moved["tasks"] == demos["tasks"] == [TASKS["StackCubes-v0"].instruction]
    episode, names = moved["episode_index"], list(TASKS["StackCubes-v0"].state_names(object_offsets=True))
    red, green = names.index("red_cube_pos_x"), names.index("green_cube_pos_x")
    for key in ("observation.state", "observation.environment_state", "action"):  # the demos first, unchanged
        np.testing.assert_array_equal(moved[key][episode < 2], demos[key])
    for copy in range(2, 6):  # copy k moves demo k % 2
        demo = demos["episode_index"] == copy % 2
        state, source = (
            moved["observation.environment_state"][episode == copy],
            demos["observation.environment_state"][demo],
        )
        assert len(state) == demo.sum()  # the expert's phases, as long as recorded
        for col, region in ((red, PICK_REGION), (green, BASE_REGION)):
            assert all(low <= v <= high for v, (low, high) in zip(state[0, col : col + 2], region, strict=True))
            assert np.linalg.norm(state[0, col : col + 2] - source[0, col : col + 2]) > 1e-3  # moved
        np.testing.assert_array_equal(moved["action"][episode == copy][:, 7], demos["action"][demo][:, 7])
        joints = moved["action"][episode == copy][:, :7] - demos["action"][demo][:, :7]
        assert np.abs(joints[0]).max() < 1e-4 < np.abs(joints).max()  # the arm starts as recorded, then moves


def test_an_existing_out_is_refused_untouched(stack_demos, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "kept").write_text("saved")
    result = run_cli([MOVE, "--demos", str(stack_demos), "--out", str(out)], check=False)
    assert result.returncode == 2 and "exists: not overwritten" in result.stderr
    assert [p.name for p in out.iterdir()] == ["kept"] and (out / "kept").read_text() == "saved"


def test_boxlid_demos_are_refused_by_name_and_nothing_is_written(tmp_path):
    record(tmp_path / "box", "BoxLid-v0", episodes=1)
    result = run_cli([MOVE, "--demos", str(tmp_path / "box"), "--out", str(tmp_path / "out")], check=False)
    assert result.returncode == 2 and "neither RingInsertion's nor StackCubes'" in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()
    result = run_cli([MOVE, "--demos", str(tmp_path / "missing"), "--out", str(tmp_path / "out")], check=False)
    assert result.returncode == 2 and "is not a LeRobotDataset root" in result.stderr


def test_camera_demos_are_refused_rather_than_copied_without_their_videos(tmp_path):
    record(tmp_path / "pixels", "StackCubes-v0", episodes=1, obs_type="pixels_state")
    result = run_cli([MOVE, "--demos", str(tmp_path / "pixels"), "--out", str(tmp_path / "out")], check=False)
    assert result.returncode == 2 and "only state demos (`--obs-type state`" in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()


@pytest.mark.parametrize("repo_id", [None, "no-user-part"])
def test_push_to_hub_without_a_user_name_repo_id_is_refused_before_any_copy(stack_demos, tmp_path, repo_id):
    args = [MOVE, "--demos", str(stack_demos), "--out", str(tmp_path / "out"), "--push-to-hub"]
    result = run_cli(args + (["--repo-id", repo_id] if repo_id else []), check=False)
    assert result.returncode == 2 and "`--push-to-hub` needs `--repo-id` 'user/name'" in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()


def test_verify_reports_the_copies_that_failed_in_the_simulator_and_finds_the_layout_seeds(stack_demos, tmp_path):
    out = tmp_path / "verified"
    result = run_cli([MOVE, "--demos", str(stack_demos), "--out", str(out), "--copies", "1", "--verify"])
    report = json.loads(result.stdout[result.stdout.index("{") :])
    assert report["episodes"] == 4 and set(report["failed_in_simulator"]) == {"layouts", "of_demos"}
    assert report["layouts_redrawn"] >= report["failed_in_simulator"]["layouts"]
    from lerobot_env_panda.moved_layouts import layout_seeds

    moved = columns(out)
    starts = [moved["observation.environment_state"][moved["episode_index"] == i][0] for i in range(2)]
    seeds = layout_seeds(stack_demos, "StackCubes-v0", starts)
    assert seeds == [20, 21]  # the recorder's `--seed 20`, one layout per episode
    with pytest.raises(ValueError, match="starts on none of the layouts its recorder drew"):
        layout_seeds(stack_demos, "StackCubes-v0", starts[::-1])

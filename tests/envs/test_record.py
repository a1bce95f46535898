"""``lerobot-panda-record``: a readable LeRobotDataset, resume, interruption safety, clear errors."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from lerobot_env_panda.panda_env import CONTROL_HZ
from lerobot_env_panda.tasks import TASKS

from tests.envs.helpers import VENV_BIN, run_cli, subprocess_env

RECORD = str(VENV_BIN / "lerobot-panda-record")


def record_args(
    root: Path, task: str = "StackCubes-v0", episodes: int = 2, obs_type: str = "state", extra: tuple[str, ...] = ()
) -> list[str]:
    return [RECORD, "--task", task, "--episodes", str(episodes), "--repo-id", "local/test", "--root", str(root),
            "--obs-type", obs_type, *extra]  # fmt: skip


def load(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/test", root=root)


@pytest.fixture(scope="module")
def state_dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("rec") / "stack_state"
    run_cli(record_args(root, episodes=2, obs_type="state", extra=("--seed", "10")))
    return root


def test_state_dataset_has_the_features_fps_and_task(state_dataset):
    ds = load(state_dataset)
    assert ds.meta.total_episodes == 2 and ds.fps == CONTROL_HZ
    assert ds.features["observation.state"]["shape"] == (8,)
    assert ds.features["observation.environment_state"]["shape"] == (14,)
    assert ds.features["observation.environment_state"]["names"] == list(TASKS["StackCubes-v0"].env_state_names)
    assert ds.features["action"]["shape"] == (8,)
    assert not ds.meta.video_keys
    assert list(ds.meta.tasks.index) == [TASKS["StackCubes-v0"].instruction]
    frame = ds[0]
    assert frame["task"] == TASKS["StackCubes-v0"].instruction
    assert frame["observation.state"].shape == (8,)
    state = json.loads((state_dataset / "meta" / "panda_recorder.json").read_text())
    assert state["next_seed"] == 12 and state["task"] == "StackCubes-v0"


def test_state_dataset_replays_the_expert(state_dataset):
    """The first episode is the expert's rollout of seed 10, frame by frame."""
    from lerobot_env_panda.experts import make_expert
    from lerobot_env_panda.panda_env import PandaEnv

    ds = load(state_dataset)
    env = PandaEnv("StackCubes-v0", obs_type="state")
    obs, _ = env.reset(seed=10)
    expert = make_expert(env)
    for index in range(5):
        action = expert(obs)
        np.testing.assert_allclose(ds[index]["action"].numpy(), action, atol=1e-6)
        np.testing.assert_allclose(
            ds[index]["observation.environment_state"].numpy(), obs["environment_state"], atol=1e-6
        )
        obs, *_ = env.step(action)


def test_rerun_resumes_to_the_requested_count(state_dataset, tmp_path):
    root = tmp_path / "copy"
    subprocess.run(["cp", "-r", str(state_dataset), str(root)], check=True)
    result = run_cli(record_args(root, episodes=3, obs_type="state"))
    report = json.loads(result.stdout[result.stdout.index("{") :])
    assert report["episodes"] == 3 and report["recorded_now"] == 1 and report["next_seed"] == 13
    ds = load(root)
    assert ds.meta.total_episodes == 3
    assert len(ds) == sum(ds.meta.episodes["length"])
    again = run_cli(record_args(root, episodes=3, obs_type="state"))
    assert json.loads(again.stdout[again.stdout.index("{") :])["recorded_now"] == 0


@pytest.mark.slow
def test_pixel_dataset_encodes_videos(tmp_path):
    root = tmp_path / "lid_pixels"
    run_cli(record_args(root, "BoxLid-v0", 1, "pixels_agent_pos", extra=("--width", "32", "--height", "32")))
    ds = load(root)
    assert sorted(ds.meta.video_keys) == ["observation.images.front", "observation.images.top"]
    assert "observation.environment_state" not in ds.features
    assert list((root / "videos").rglob("*.mp4"))
    frame = ds[len(ds) - 1]
    assert frame["observation.images.top"].shape == (3, 32, 32)
    assert frame["task"] == TASKS["BoxLid-v0"].instruction


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_leaves_a_valid_dataset_that_resumes(tmp_path, sig):
    root = tmp_path / "interrupted"
    proc = subprocess.Popen(record_args(root, episodes=500), env=subprocess_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    state_file = root / "meta" / "panda_recorder.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if state_file.is_file() and json.loads(state_file.read_text())["next_seed"] >= 3:
            break
        time.sleep(0.1)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-3000:]
    assert "rerun the same command to resume" in err
    n = load(root).meta.total_episodes
    assert 2 <= n < 500
    run_cli(record_args(root, episodes=n + 1))
    ds = load(root)
    assert ds.meta.total_episodes == n + 1 and len(ds) == sum(ds.meta.episodes["length"])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"task": "BoxLid-v0"}, "task 'StackCubes-v0' (asked 'BoxLid-v0')"),
        ({"obs_type": "pixels_state"}, "features"),
    ],
)
def test_incompatible_root_is_refused_untouched(state_dataset, change, message):
    before = sorted(p.stat().st_mtime_ns for p in state_dataset.rglob("*") if p.is_file())
    args = record_args(state_dataset, change.get("task", "StackCubes-v0"), 5, change.get("obs_type", "state"))
    result = run_cli(args, check=False)
    assert result.returncode == 2 and "incompatible dataset" in result.stderr and message in result.stderr
    assert sorted(p.stat().st_mtime_ns for p in state_dataset.rglob("*") if p.is_file()) == before


def test_root_that_is_not_a_dataset_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("keep me")
    result = run_cli(record_args(tmp_path), check=False)
    assert result.returncode == 2 and "is not a LeRobot dataset" in result.stderr
    assert (tmp_path / "notes.txt").read_text() == "keep me"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--task", "Foo-v0"], "`--task` 'Foo-v0' is unknown"),
        (["--episodes", "0"], "`--episodes` (0) must be >= 1"),
        (["--obs-type", "rgb"], "`--obs-type` 'rgb' is unknown"),
        (["--repo-id", "noslash"], "`--repo-id` 'noslash' must look like 'user/name'"),
    ],
)
def test_bad_arguments_get_clear_errors(tmp_path, capsys, args, message):
    from lerobot_env_panda.record import parse_args

    base = {"--task": "StackCubes-v0", "--episodes": "1", "--repo-id": "local/x", "--root": str(tmp_path / "r")}
    base.update(dict(zip(args[::2], args[1::2], strict=True)))
    with pytest.raises(SystemExit) as exit_info:
        parse_args([item for pair in base.items() for item in pair])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err

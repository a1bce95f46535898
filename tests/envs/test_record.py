"""``lerobot-panda-record``: a readable LeRobotDataset, resume, interruption and kill safety, clear errors."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from lerobot_env_panda.panda_env import CONTROL_HZ
from lerobot_env_panda.record_commit import STATE_FILE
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
    assert ds.features["observation.environment_state"]["shape"] == (7,)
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


def test_grip_pose_dataset_holds_the_experts_poses(tmp_path):
    from lerobot_env_panda.experts import make_expert
    from lerobot_env_panda.panda_env import PandaEnv

    root = tmp_path / "box_lid_pose"
    run_cli(record_args(root, task="BoxLid-v0", episodes=1, extra=("--action-type", "grip_pose")))
    ds = load(root)
    assert ds.features["action"]["shape"] == (5,) and ds.features["action"]["names"][-1] == "gripper_command"
    env = PandaEnv("BoxLid-v0", obs_type="state", action_type="grip_pose")
    obs, _ = env.reset(seed=0)
    expert = make_expert(env)
    for index in range(5):
        action = expert(obs)
        np.testing.assert_allclose(ds[index]["action"].numpy(), action, atol=1e-6)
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


def committed_episodes(root: Path) -> int:
    state_file = root / "meta" / "panda_recorder.json"
    return json.loads(state_file.read_text())["committed"]["episodes"] if state_file.is_file() else 0


def kill_during_a_rollout(proc: subprocess.Popen, root: Path, after: int) -> int:
    """SIGKILL the recorder in the rollout that follows ``after`` commits; return the commits then."""
    deadline = time.monotonic() + 120
    while committed_episodes(root) < after:
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"the recorder did not commit {after} episodes in time (exit code {proc.poll()})")
        time.sleep(0.02)
    time.sleep(0.3)  # past the publish and resume (~0.15 s), inside the next RingInsertion rollout (~0.6 s)
    proc.kill()
    proc.wait(timeout=30)
    return committed_episodes(root)


def assert_contiguous_expert_episodes(root: Path, task: str, episodes: int) -> None:
    """Episodes 0..n-1, frame counts as in ``meta/episodes``, episode i from seed i (none lost, none repeated)."""
    from lerobot_env_panda.panda_env import PandaEnv

    ds = load(root)
    meta = ds.meta.episodes
    assert ds.meta.total_episodes == episodes and list(meta["episode_index"]) == list(range(episodes))
    frames_per_episode = Counter(int(index) for index in ds.hf_dataset["episode_index"])
    assert [frames_per_episode[i] for i in range(episodes)] == list(meta["length"])
    env = PandaEnv(task, obs_type="state")
    for episode in range(episodes):
        obs, _ = env.reset(seed=episode)
        first = ds[meta["dataset_from_index"][episode]]
        np.testing.assert_allclose(first["observation.environment_state"].numpy(), obs["environment_state"], atol=1e-6)


@pytest.mark.slow
def test_sigkill_mid_rollout_keeps_every_finished_episode_and_resumes(tmp_path):
    root = tmp_path / "killed"
    args = record_args(root, "RingInsertion-v0", episodes=500)
    proc = subprocess.Popen(args, env=subprocess_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    n = kill_during_a_rollout(proc, root, after=2)
    assert proc.returncode == -signal.SIGKILL
    assert_contiguous_expert_episodes(root, "RingInsertion-v0", n)
    result = run_cli(record_args(root, "RingInsertion-v0", episodes=n + 2))
    assert "repaired" not in result.stderr  # a kill outside a publish leaves the root nothing to repair
    assert_contiguous_expert_episodes(root, "RingInsertion-v0", n + 2)


def leave_a_killed_staged_write(root: Path) -> None:
    """What a kill while LeRobot writes episode 2 leaves: the staging mirror, a data file without footer."""
    staging = root / ".panda_recorder_staging"
    shutil.copytree(root / "meta", staging / "meta")
    (staging / "data" / "chunk-000").mkdir(parents=True)
    (staging / "data" / "chunk-000" / "file-002.parquet").write_bytes(b"PAR1 no footer")


def leave_an_interrupted_publish(root: Path) -> None:
    """What a kill between the last two renames of publishing episode 2 leaves: all but info.json."""
    data = root / "data" / "chunk-000"
    shutil.copyfile(data / "file-001.parquet", data / "file-002.parquet")
    episodes_file = root / "meta" / "episodes" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(episodes_file)
    extra = table.slice(1, 1)
    extra = extra.set_column(extra.schema.get_field_index("episode_index"), "episode_index", pa.array([2]))
    pq.write_table(pa.concat_tables([table, extra]), episodes_file)
    (root / "meta" / "stats.json").write_text("{}")
    shutil.copyfile(root / "meta" / "info.json", root / "meta" / "info.json.publishing")


@pytest.mark.parametrize(
    ("damage", "repaired"), [(leave_a_killed_staged_write, False), (leave_an_interrupted_publish, True)]
)
def test_rerun_resumes_after_a_kill_inside_a_write(state_dataset, tmp_path, caplog, damage, repaired):
    from lerobot_env_panda.record import main

    root = tmp_path / "damaged"
    shutil.copytree(state_dataset, root)
    damage(root)
    assert load(root).meta.total_episodes == 2  # loads with the 2 committed episodes even so
    main(record_args(root, episodes=3)[1:])
    assert ("repaired what an interrupted publish left after the 2 committed episodes" in caplog.text) == repaired
    ds = load(root)
    assert ds.meta.total_episodes == 3 and list(ds.meta.episodes["episode_index"]) == [0, 1, 2]
    assert len(ds) == sum(ds.meta.episodes["length"]) == ds.meta.total_frames
    assert sorted(p.name for p in root.glob("data/*/*")) == [f"file-00{i}.parquet" for i in range(3)]
    assert sorted(p.name for p in root.iterdir()) == ["data", "meta"]
    assert not list(root.glob("meta/**/*.publishing"))
    assert json.loads((root / "meta" / "panda_recorder.json").read_text())["next_seed"] == 13


def missing_committed_data_file(root: Path) -> None:
    (root / "data" / "chunk-000" / "file-000.parquet").unlink()


def footerless_episode_list(root: Path) -> None:
    """What a recorder that did not finalize after every episode left when killed mid-episode."""
    episodes_file = root / "meta" / "episodes" / "chunk-000" / "file-000.parquet"
    episodes_file.write_bytes(episodes_file.read_bytes()[:-100])


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (missing_committed_data_file, "committed file data/chunk-000/file-000.parquet is missing or unreadable"),
        (footerless_episode_list, "LeRobot writes a parquet footer only when it finalizes"),
    ],
)
def test_root_that_contradicts_its_commit_record_is_refused_untouched(state_dataset, tmp_path, capsys, damage, message):
    from lerobot_env_panda.record import main

    root = tmp_path / "broken"
    shutil.copytree(state_dataset, root)
    damage(root)
    before = sorted((str(p), p.stat().st_mtime_ns) for p in root.rglob("*"))
    with pytest.raises(SystemExit) as exit_info:
        main(record_args(root, episodes=3)[1:])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"`--root` {root} cannot be resumed: " in err and message in err and "record into a new directory" in err
    assert sorted((str(p), p.stat().st_mtime_ns) for p in root.rglob("*")) == before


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


def test_root_recorded_with_distractors_by_colour_refuses_them_by_position(tmp_path):
    root = tmp_path / "ring"
    run_cli(record_args(root, "RingInsertion-v0", episodes=1))
    before = sorted(p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file())
    result = run_cli(record_args(root, "RingInsertion-v0", 2, extra=("--sort-distractors",)), check=False)
    assert result.returncode == 2 and "incompatible dataset" in result.stderr
    assert "near_other_ring_pos_x" in result.stderr
    assert sorted(p.stat().st_mtime_ns for p in root.rglob("*") if p.is_file()) == before


@pytest.mark.parametrize(
    ("flag", "key", "stored"),
    [
        ("--perturb-waypoints", "perturb_waypoints", True),
        ("--no-pauses", "pauses", False),
        ("--grasp-misses", "grasp_misses", True),
    ],
)
def test_another_expert_keeps_the_layouts_and_refuses_a_plain_root(tmp_path, flag, key, stored):
    """``--perturb-waypoints``, ``--no-pauses`` and ``--grasp-misses`` record the same layout (first
    observation) with other actions (the perturbed and grasp-miss experts' as many, the one without pauses
    fewer); a root recorded by the plain expert is refused untouched rather than mixed with the other
    expert's episodes."""
    plain, other = tmp_path / "plain", tmp_path / "other"
    run_cli(record_args(plain, "RingInsertion-v0", episodes=1))
    run_cli(record_args(other, "RingInsertion-v0", episodes=1, extra=(flag,)))
    a, b = load(plain), load(other)
    key_obs = "observation.environment_state"
    np.testing.assert_array_equal(a[0][key_obs].numpy(), b[0][key_obs].numpy())
    actions = [np.stack([d[i]["action"].numpy() for i in range(len(d))]) for d in (a, b)]
    if flag == "--no-pauses":
        assert len(actions[1]) < len(actions[0])
    else:
        assert actions[0].shape == actions[1].shape and np.abs(actions[0] - actions[1]).max() > 0.01
    assert json.loads((other / STATE_FILE).read_text())[key] is stored
    before = sorted(p.stat().st_mtime_ns for p in plain.rglob("*") if p.is_file())
    result = run_cli(record_args(plain, "RingInsertion-v0", 2, extra=(flag,)), check=False)
    assert result.returncode == 2 and f"{key} {not stored} (asked {stored})" in result.stderr
    assert sorted(p.stat().st_mtime_ns for p in plain.rglob("*") if p.is_file()) == before


def test_seed_list_records_those_layouts_in_order_and_refuses_another_list(tmp_path):
    from lerobot_env_panda.panda_env import PandaEnv

    root = tmp_path / "listed"
    run_cli(record_args(root, episodes=2, extra=("--seed-list", "12,5,9")))
    ds = load(root)
    env = PandaEnv("StackCubes-v0", obs_type="state")
    firsts = [ds[int(i)]["observation.environment_state"].numpy() for i in ds.meta.episodes["dataset_from_index"]]
    for first, seed in zip(firsts, (12, 5), strict=True):
        np.testing.assert_allclose(first, env.reset(seed=seed)[0]["environment_state"], atol=1e-6)
    assert json.loads((root / STATE_FILE).read_text())["next_seed"] == 9
    result = run_cli(record_args(root, episodes=3, extra=("--seed-list", "12,5,8")), check=False)
    assert result.returncode == 2 and "seed_list [12, 5, 9] (asked [12, 5, 8])" in result.stderr
    resumed = run_cli(record_args(root, episodes=3, extra=("--seed-list", "12,5,9")))
    assert json.loads(resumed.stdout[resumed.stdout.index("{") :])["next_seed"] is None
    assert load(root).meta.total_episodes == 3


def test_used_up_seed_list_is_an_error_that_keeps_the_root(tmp_path):
    """Every listed seed fails (a 5-step time limit): the recorder says so and leaves its empty root committed."""
    root = tmp_path / "used_up"
    result = run_cli(record_args(root, episodes=1, extra=("--seed-list", "3,4", "--max-steps", "5")), check=False)
    assert result.returncode == 1 and "`--seed-list` is used up with 0 of 1 episodes (2 discarded)" in result.stderr
    state = json.loads((root / STATE_FILE).read_text())
    assert state["next_seed"] is None and state["discarded"] == 2 and state["committed"]["episodes"] == 0
    assert json.loads((root / "meta" / "info.json").read_text())["total_episodes"] == 0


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
        (["--action-type", "ee"], "`--action-type` 'ee' is unknown"),
        (["--repo-id", "noslash"], "`--repo-id` 'noslash' must look like 'user/name'"),
        (["--seed-list", "1,x"], "'1,x' is not a comma-separated list of integers"),
        (["--seed-list", "4,4"], "'4,4' must hold distinct non-negative seeds"),
        (["--seed-list", "4", "--episodes", "2"], "`--seed-list` holds 1 seeds, fewer than `--episodes` (2)"),
        (["--seed-list", "4", "--seed", "3"], "not allowed with argument"),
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

"""The suite through LeRobot itself: plugin discovery, ``EnvConfig``, real lerobot-eval / lerobot-train."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from tests.envs.helpers import VENV_BIN, run_cli, subprocess_env

DISCOVER = textwrap.dedent(
    """
    import json
    from lerobot.utils.import_utils import register_third_party_plugins
    register_third_party_plugins()  # what lerobot-train / lerobot-eval do; no direct import
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.factory import make_env, make_env_config
    from lerobot.envs.utils import env_to_policy_features, preprocess_observation

    cfg = make_env_config("panda", task="BoxLid-v0", obs_type="pixels_state",
                          observation_width=32, observation_height=24, episode_length=9)
    envs = make_env(cfg, n_envs=1)
    vec = envs["panda"][0]
    obs, info = vec.reset(seed=[0])
    batch = preprocess_observation(obs)
    print(json.dumps({
        "known": "panda" in EnvConfig.get_known_choices(),
        "cls": type(cfg).__name__, "gym_id": cfg.gym_id, "fps": cfg.fps,
        "policy_features": {k: list(v.shape) for k, v in env_to_policy_features(cfg).items()},
        "batch": {k: list(v.shape) for k, v in batch.items()},
        "max_steps": vec.call("_max_episode_steps")[0],
        "task": vec.call("task")[0], "description": vec.call("task_description")[0],
        "is_success": [bool(x) for x in info["is_success"]],
    }))
    vec.close()
    """
)


def test_envconfig_is_registered_through_plugin_discovery():
    result = subprocess.run([sys.executable, "-c", DISCOVER], env=subprocess_env(), capture_output=True, text=True,
                            timeout=180)  # fmt: skip
    assert result.returncode == 0, result.stderr[-4000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["known"] and report["cls"] == "PandaEnvConfig"
    assert report["gym_id"] == "lerobot_env_panda/BoxLid-v0" and report["fps"] == 20
    assert report["policy_features"] == {
        "action": [8],
        "observation.state": [8],
        "observation.environment_state": [8],
        "observation.images.top": [3, 24, 32],
        "observation.images.front": [3, 24, 32],
    }
    assert report["batch"] == {
        "observation.images.top": [1, 3, 24, 32],
        "observation.images.front": [1, 3, 24, 32],
        "observation.environment_state": [1, 8],
        "observation.state": [1, 8],
    }
    assert report["max_steps"] == 9 and report["task"] == "BoxLid-v0"
    assert report["description"].startswith("Grasp the handle") and report["is_success"] == [False]


def test_envconfig_validates_its_fields():
    from lerobot_env_panda.configs import PandaEnvConfig

    with pytest.raises(ValueError, match="`task` 'Foo-v0' is unknown"):
        PandaEnvConfig(task="Foo-v0")
    with pytest.raises(ValueError, match="`obs_type` 'rgb' is unknown"):
        PandaEnvConfig(obs_type="rgb")
    with pytest.raises(ValueError, match=r"`fps` \(30\) must equal the env control rate \(20\)"):
        PandaEnvConfig(fps=30)
    cfg = PandaEnvConfig()
    assert cfg.task == "StackCubes-v0" and cfg.episode_length == 300 and cfg.obs_type == "pixels_agent_pos"
    assert set(cfg.features) == {"action", "agent_pos", "pixels/top", "pixels/front"}
    assert cfg.gym_kwargs["max_episode_steps"] == 300


@pytest.mark.parametrize(
    ("task", "options", "dim", "last_name"),
    [
        ("RingInsertion-v0", {"object_offsets": True}, 20, "red_ring_from_peg_top_z"),
        ("StackCubes-v0", {"object_offsets": True, "fine_offsets": True}, 19, "fine_red_cube_from_stacked_z"),
    ],
)
def test_envconfig_offsets_reach_the_features_the_env_and_the_recorder(task, options, dim, last_name):
    from lerobot.envs.factory import make_env
    from lerobot_env_panda.configs import PandaEnvConfig
    from lerobot_env_panda.record import dataset_features

    cfg = PandaEnvConfig(task=task, obs_type="state", **options)
    assert cfg.features["environment_state"].shape == (dim,)
    vec = make_env(cfg, n_envs=1)["panda"][0]
    try:
        obs, _ = vec.reset(seed=[0])
        assert obs["environment_state"].shape == (1, dim)
    finally:
        vec.close()
    names = dataset_features(task, "state", 0, 0, **options)["observation.environment_state"]
    assert names["shape"] == (dim,) and names["names"][-1] == last_name
    assert PandaEnvConfig(task="RingInsertion-v0", obs_type="state").features["environment_state"].shape == (14,)


def test_fine_offsets_without_the_offsets_are_refused_by_the_envconfig_and_the_recorder(capsys):
    from lerobot_env_panda.configs import PandaEnvConfig
    from lerobot_env_panda.record import parse_args

    with pytest.raises(ValueError, match="it needs `object_offsets`"):
        PandaEnvConfig(task="StackCubes-v0", obs_type="state", fine_offsets=True)
    with pytest.raises(SystemExit):
        parse_args(["--task", "StackCubes-v0", "--episodes", "1", "--repo-id", "a/b", "--root", "x", "--fine-offsets"])
    assert "`--fine-offsets` magnifies the object offsets: it needs `--object-offsets`" in capsys.readouterr().err


def test_envconfig_sort_distractors_reaches_the_env_and_the_recorder():
    from lerobot.envs.factory import make_env
    from lerobot_env_panda.configs import PandaEnvConfig
    from lerobot_env_panda.record import dataset_features

    cfg = PandaEnvConfig(task="RingInsertion-v0", obs_type="state", sort_distractors=True)
    vec = make_env(cfg, n_envs=1)["panda"][0]
    try:
        vec.reset(seed=[0])
        assert vec.envs[0].unwrapped.sort_distractors
    finally:
        vec.close()
    names = dataset_features("RingInsertion-v0", "state", 0, 0, sort_distractors=True)
    assert names["observation.environment_state"]["names"][6:8] == ["near_other_ring_pos_x", "near_other_ring_pos_y"]


def test_envconfig_action_type_reaches_the_features_the_env_and_the_recorder():
    from lerobot.envs.factory import make_env
    from lerobot_env_panda.configs import PandaEnvConfig
    from lerobot_env_panda.record import dataset_features

    with pytest.raises(ValueError, match="`action_type` 'ee' is unknown"):
        PandaEnvConfig(action_type="ee")
    assert PandaEnvConfig().features["action"].shape == (8,)
    cfg = PandaEnvConfig(task="BoxLid-v0", obs_type="state", action_type="grip_pose")
    assert cfg.features["action"].shape == (5,) and cfg.gym_kwargs["action_type"] == "grip_pose"
    vec = make_env(cfg, n_envs=1)["panda"][0]
    try:
        vec.reset(seed=[0])
        obs, *_ = vec.step(np.array([[0.5, 0.0, 0.3, 0.0, 1.0]], dtype=np.float32))
        assert obs["agent_pos"].shape == (1, 8)
    finally:
        vec.close()
    action = dataset_features("BoxLid-v0", "state", 0, 0, action_type="grip_pose")["action"]
    assert action["shape"] == (5,) and action["names"][:4] == ["grip_x", "grip_y", "grip_z", "grip_yaw"]


@pytest.mark.slow
@pytest.mark.parametrize("batch_size", [1, 2])
def test_lerobot_eval_runs_a_tiny_act_on_the_suite(tiny_act_state_policy, tmp_path, batch_size):
    out = tmp_path / "eval"
    run_cli(
        [
            str(VENV_BIN / "lerobot-eval"),
            f"--policy.path={tiny_act_state_policy}",
            "--policy.device=cpu",
            "--env.type=panda",
            "--env.task=StackCubes-v0",
            "--env.obs_type=state",
            "--env.episode_length=12",
            "--eval.n_episodes=2",
            f"--eval.batch_size={batch_size}",
            f"--output_dir={out}",
        ],
        cwd=tmp_path,
    )
    info = json.loads((out / "eval_info.json").read_text())
    overall = info["overall"]
    assert overall["n_episodes"] == 2
    assert {"avg_sum_reward", "avg_max_reward", "pc_success", "eval_s"} <= set(overall)
    assert info["per_task"][0]["task_group"] == "panda"
    assert len(info["per_task"][0]["metrics"]["successes"]) == 2
    assert len(list((out / "videos").rglob("*.mp4"))) == 2


@pytest.mark.slow
def test_lerobot_eval_with_cameras_in_forkserver_workers(tiny_act_pixel_policy, tmp_path):
    """Pixel observations through AsyncVectorEnv workers: each creates its own EGL context lazily."""
    out = tmp_path / "eval"
    run_cli(
        [
            str(VENV_BIN / "lerobot-eval"),
            f"--policy.path={tiny_act_pixel_policy}",
            "--policy.device=cpu",
            "--env.type=panda",
            "--env.task=BoxLid-v0",
            "--env.observation_height=64",
            "--env.observation_width=64",
            "--env.episode_length=8",
            "--eval.n_episodes=2",
            "--eval.batch_size=2",
            f"--output_dir={out}",
        ],
        cwd=tmp_path,
    )
    overall = json.loads((out / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 2 and len(overall["video_paths"]) == 2


@pytest.mark.slow
def test_lerobot_train_evaluates_on_the_suite_during_training(tmp_path):
    root = tmp_path / "demo"
    run_cli([str(VENV_BIN / "lerobot-panda-record"), "--task", "StackCubes-v0", "--episodes", "2",
             "--repo-id", "local/panda_demo", "--root", str(root), "--obs-type", "state"])  # fmt: skip
    out = tmp_path / "train"
    result = run_cli(
        [
            str(VENV_BIN / "lerobot-train"),
            "--policy.type=act",
            "--policy.dim_model=32",
            "--policy.n_heads=2",
            "--policy.dim_feedforward=64",
            "--policy.n_encoder_layers=1",
            "--policy.n_decoder_layers=1",
            "--policy.chunk_size=5",
            "--policy.n_action_steps=5",
            "--policy.use_vae=false",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--dataset.repo_id=local/panda_demo",
            f"--dataset.root={root}",
            "--env.type=panda",
            "--env.task=StackCubes-v0",
            "--env.obs_type=state",
            "--env.episode_length=10",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            "--env_eval_freq=2",
            "--steps=2",
            "--batch_size=4",
            "--save_freq=2",
            "--num_workers=0",
            "--wandb.enable=false",
            f"--output_dir={out}",
        ],
        cwd=tmp_path,
    )
    log = result.stdout + result.stderr
    assert "Eval policy at step 2" in log and "Suite overall aggregated" in log, log[-3000:]
    assert list((out / "eval").rglob("*.mp4")), "the in-training eval wrote no rollout video"
    assert (out / "checkpoints" / "last" / "pretrained_model" / "config.json").is_file()

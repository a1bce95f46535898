"""QIL end to end on the Panda suite through the real tools: a dataset written by lerobot-panda-record,
a multi-task-ready (`style=task`) QIL trained by lerobot-train, evaluated by lerobot-eval in both
latent modes and with vector envs."""

import json

import pytest

from tests.conftest import TINY_POLICY_ARGS, run_cli

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def panda_checkpoint(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("panda")
    data = tmp / "data"
    run_cli(
        ["lerobot-panda-record", "--task", "StackCubes-v0", "--episodes", "2", "--repo-id", "local/panda_tiny"]
        + ["--root", str(data), "--obs-type", "state"],
        cwd=tmp,
    )
    run_cli(
        [
            "lerobot-train",
            "--policy.type=qil",
            *TINY_POLICY_ARGS,
            "--policy.style=task",
            "--dataset.repo_id=local/panda_tiny",
            f"--dataset.root={data}",
            f"--output_dir={tmp / 'train'}",
            "--steps=4",
            "--batch_size=8",
            "--save_freq=4",
            "--num_workers=0",
            "--env_eval_freq=0",
            "--wandb.enable=false",
        ],
        cwd=tmp,
    )
    return tmp / "train" / "checkpoints" / "last" / "pretrained_model"


@pytest.mark.parametrize("source, batch_size", [("recent_actions", 1), ("prior", 2)])
def test_lerobot_eval_runs_qil_on_the_panda_env(panda_checkpoint, tmp_path, source, batch_size):
    config = json.loads((panda_checkpoint / "config.json").read_text())
    assert config["tasks"] == ["Pick up the red cube and stack it on top of the green cube."]
    run_cli(
        [
            "lerobot-eval",
            f"--policy.path={panda_checkpoint}",
            f"--policy.latent_source={source}",
            "--policy.device=cpu",
            "--env.type=panda",
            "--env.task=StackCubes-v0",
            "--env.obs_type=state",
            "--env.episode_length=25",
            "--eval.n_episodes=2",
            f"--eval.batch_size={batch_size}",
            "--seed=100000",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        cwd=tmp_path,
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    metrics = info["per_task"][0]["metrics"]
    assert info["overall"]["n_episodes"] == 2 and len(metrics["successes"]) == 2
    assert all(0 <= reward <= 2 for reward in metrics["max_rewards"])  # staged reward: 2 subtasks

"""QIL end to end on the Panda suite through the real tools: a dataset written by lerobot-panda-record,
a multi-task-ready (`style=task`) QIL trained by lerobot-train, evaluated by lerobot-eval in both
latent modes and with vector envs."""

import json

import pytest
from torchcodec.decoders import VideoDecoder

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


def _eval_videos(checkpoint, out, batch_size) -> tuple[dict, list]:
    run_cli(
        ["lerobot-eval", f"--policy.path={checkpoint}", "--policy.device=cpu", "--env.type=panda"]
        + ["--env.task=StackCubes-v0", "--env.obs_type=state", "--env.episode_length=15", "--eval.n_episodes=4"]
        + [f"--eval.batch_size={batch_size}", "--seed=100000", f"--output_dir={out}"],
        cwd=out.parent,
    )
    metrics = json.loads((out / "eval_info.json").read_text())["per_task"][0]["metrics"]
    return metrics, [VideoDecoder(path)[:].float() for path in metrics["video_paths"]]


def test_eval_batch_size_does_not_change_the_episodes(panda_checkpoint, tmp_path):
    """Episode i gets seed 100000 + i whatever the vector env size: the rendered rollouts (cube layout and
    arm motion) and the rewards of 4 async envs match the one-env run episode by episode."""
    one, one_videos = _eval_videos(panda_checkpoint, tmp_path / "one", 1)
    four, four_videos = _eval_videos(panda_checkpoint, tmp_path / "four", 4)
    assert one["sum_rewards"] == four["sum_rewards"] and one["successes"] == four["successes"]
    assert len(one_videos) == len(four_videos) == 4
    for a, b in zip(one_videos, four_videos, strict=True):
        assert a.shape == b.shape and (a - b).abs().mean() < 0.5  # codec noise only
    # ... and the comparison has power: different seeds render visibly different episodes.
    assert (one_videos[0][-1] - one_videos[1][-1]).abs().mean() > 2


def test_lerobot_eval_names_an_env_configured_unlike_the_dataset(panda_checkpoint, tmp_path):
    # The checkpoint was trained on 7-dim environment_state; object_offsets makes the env emit 13 dims.
    with pytest.raises(AssertionError) as failure:
        run_cli(
            ["lerobot-eval", f"--policy.path={panda_checkpoint}", "--policy.device=cpu", "--env.type=panda"]
            + ["--env.task=StackCubes-v0", "--env.obs_type=state", "--env.object_offsets=true"]
            + ["--env.episode_length=5", "--eval.n_episodes=1", "--eval.batch_size=1", f"--output_dir={tmp_path}"],
            cwd=tmp_path,
        )
    assert "'observation.environment_state' has per-sample shape (13,), but the policy expects (7,)" in str(
        failure.value
    )

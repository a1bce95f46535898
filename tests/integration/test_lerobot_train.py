"""Real `lerobot-train --policy.type=qil` runs, discovery through LeRobot's own plugin loader, and
loading the checkpoint the way another LeRobot pipeline would (in a fresh process)."""

import json
import subprocess
import sys
import textwrap

import pytest

from tests.conftest import run_cli

LOAD_AND_ACT = textwrap.dedent(
    """
    import json, sys, torch
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.factory import make_policy, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()  # what lerobot-train / lerobot-eval do; no direct import of the plugin
    ckpt, root, source = sys.argv[1], sys.argv[2], sys.argv[3]
    cfg = PreTrainedConfig.from_pretrained(ckpt)
    cfg.pretrained_path = ckpt
    cfg.latent_source = source
    meta = LeRobotDatasetMetadata("local/qil_tiny", root=root)
    policy = make_policy(cfg, ds_meta=meta)
    pre, post = make_pre_post_processors(cfg, pretrained_path=ckpt)
    frame = LeRobotDataset("local/qil_tiny", root=root)[0]
    obs = {k: v for k, v in frame.items() if k.startswith("observation")}
    policy.reset()
    actions = [post(policy.select_action(pre(obs))) for _ in range(7)]
    out = torch.stack(actions)
    print(json.dumps({"cls": type(policy).__name__, "shape": list(out.shape),
                      "finite": bool(torch.isfinite(out).all()), "source": policy.config.latent_source}))
    """
)


def test_plugin_is_discovered_by_lerobot():
    code = (
        "from lerobot.utils.import_utils import register_third_party_plugins\n"
        "register_third_party_plugins()\n"
        "from lerobot.policies.factory import make_policy_config, get_policy_class\n"
        "print(type(make_policy_config('qil')).__name__, get_policy_class('qil').__name__)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip().splitlines()[-1] == "QILConfig QILPolicy"


def test_lerobot_train_help_lists_qil_fields(tmp_path):
    help_text = run_cli(["lerobot-train", "--policy.type=qil", "--help"], cwd=tmp_path).stdout
    for name in ("quantizer", "codebook_size", "latent_source", "quantization_weight", "style", "fsq_levels"):
        assert f"--policy.{name}" in help_text


@pytest.mark.slow
def test_training_writes_a_qil_checkpoint(trained_checkpoint):
    config = json.loads((trained_checkpoint / "config.json").read_text())
    assert config["type"] == "qil"
    assert config["quantizer"] == "vq" and config["codebook_size"] == 8
    for name in (
        "model.safetensors",
        "policy_preprocessor.json",
        "policy_postprocessor.json",
        "train_config.json",
    ):
        assert (trained_checkpoint / name).is_file(), name
    log = (trained_checkpoint.parents[2] / "train.log").read_text()
    for metric in ("reconstruction_loss:", "quantization_loss:", "codebook_perplexity:", "codebook_usage:"):
        assert metric in log  # lerobot-train logs the policy's loss dict: codebook health is visible


@pytest.mark.slow
@pytest.mark.parametrize("source", ["recent_actions", "prior"])
def test_checkpoint_loads_in_a_fresh_process_and_acts(trained_checkpoint, tiny_dataset, source):
    result = subprocess.run(
        [sys.executable, "-c", LOAD_AND_ACT, str(trained_checkpoint), str(tiny_dataset), source],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report == {"cls": "QILPolicy", "shape": [7, 1, 8], "finite": True, "source": source}

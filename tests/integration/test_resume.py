"""A QIL run killed after a checkpoint resumes with `--resume=true` and ends where an uninterrupted run
with the same seed ends: same losses, same weights, same EMA codebook statistics, same optimizer state.

Batches are the whole tiny dataset (96 frames), dropout is 0 and so is `kl_weight` (with the default 10
the encoder samples z_c, and the draws after a resume do not line up with the uninterrupted run's: the
losses part in the third decimal), so the only difference between the two runs could be the order of
samples inside a batch (a float-summation-order effect, ~1e-6 relative on CPU). Hence the 1e-4
tolerance; a codebook or optimizer state that was not restored differs by far more.
"""

import os
import re
import signal
import subprocess
import time

import pytest
import torch
from safetensors.torch import load_file

from tests.conftest import TINY_POLICY_ARGS, VENV_BIN

pytestmark = pytest.mark.slow
LOSS = re.compile(r"step:(\d+) .*? loss:([0-9.]+)")


def train_args(root, out):
    return [
        str(VENV_BIN / "lerobot-train"),
        "--policy.type=qil",
        *TINY_POLICY_ARGS,
        "--policy.quantizer=ema",
        "--policy.dropout=0",
        "--policy.kl_weight=0",
        "--dataset.repo_id=local/qil_tiny",
        f"--dataset.root={root}",
        f"--output_dir={out}",
        "--steps=12",
        "--batch_size=96",
        "--save_freq=4",
        "--log_freq=1",
        "--num_workers=0",
        "--env_eval_freq=0",
        "--wandb.enable=false",
        "--seed=7",
    ]


def losses(text: str) -> dict[int, float]:
    return {int(step): float(loss) for step, loss in LOSS.findall(text)}


@pytest.fixture(scope="module")
def runs(tiny_dataset, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("resume")
    env = {**os.environ, "WANDB_MODE": "disabled"}
    full = subprocess.run(train_args(tiny_dataset, tmp / "full"), capture_output=True, text=True, env=env)
    assert full.returncode == 0, full.stderr[-3000:]

    log = tmp / "killed.log"
    proc = subprocess.Popen(
        train_args(tiny_dataset, tmp / "killed"), stdout=log.open("w"), stderr=subprocess.STDOUT, env=env
    )
    last = tmp / "killed/checkpoints/last"
    deadline = time.time() + 300
    while not (last.is_symlink() and os.readlink(last).endswith("000004")):
        assert proc.poll() is None and time.time() < deadline, log.read_text()[-3000:]
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = max(losses(log.read_text()))
    assert killed_at < 12, "the run finished before it could be killed"

    config = last / "pretrained_model/train_config.json"
    resumed = subprocess.run(
        [str(VENV_BIN / "lerobot-train"), "--resume=true", f"--config_path={config}"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    return {
        "full": (losses(full.stdout + full.stderr), tmp / "full/checkpoints/000012"),
        "first": losses(log.read_text()),
        "resumed": (losses(resumed.stdout + resumed.stderr), tmp / "killed/checkpoints/000012"),
    }


def test_same_seed_gives_the_same_first_losses(runs):
    full, first = runs["full"][0], runs["first"]
    assert [full[s] for s in range(1, 5)] == [first[s] for s in range(1, 5)]


def test_resumed_run_ends_at_the_requested_step_with_the_same_loss(runs):
    (full, _), (resumed, _) = runs["full"], runs["resumed"]
    assert min(resumed) == 5 and max(resumed) == 12
    for step in range(5, 13):
        assert resumed[step] == pytest.approx(full[step], abs=2e-3)  # the log prints 3 decimals


def test_resumed_weights_codebook_and_optimizer_match(runs):
    (_, full_dir), (_, resumed_dir) = runs["full"], runs["resumed"]
    full = load_file(full_dir / "pretrained_model/model.safetensors")
    resumed = load_file(resumed_dir / "pretrained_model/model.safetensors")
    assert full.keys() == resumed.keys()
    ema_keys = [k for k in full if k.startswith("quantizer.vq._codebook.")]
    assert {"quantizer.vq._codebook.embed", "quantizer.vq._codebook.cluster_size"} <= set(ema_keys)
    for key in full:
        torch.testing.assert_close(resumed[key], full[key], atol=1e-4, rtol=1e-4, msg=key)
    full_opt = load_file(full_dir / "training_state/optimizer_state.safetensors")
    resumed_opt = load_file(resumed_dir / "training_state/optimizer_state.safetensors")
    for key in full_opt:
        torch.testing.assert_close(resumed_opt[key], full_opt[key], atol=1e-4, rtol=1e-4, msg=key)

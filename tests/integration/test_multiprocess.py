"""Data-parallel training through LeRobot's own Accelerate path: two CPU processes (gloo) train,
checkpoint and resume, and the EMA codebook stays identical on both ranks."""

import os
import subprocess

import pytest
import torch

from tests.conftest import TINY_POLICY_ARGS, VENV_BIN

pytestmark = pytest.mark.slow


def accelerate(args: list[str], probe_dir, timeout=420) -> subprocess.CompletedProcess:
    env = {**os.environ, "WANDB_MODE": "disabled", "QIL_PROBE_DIR": str(probe_dir), "OMP_NUM_THREADS": "1"}
    # `--cpu` alone picks accelerate's MPI launcher (one process without mpirun); `--multi_gpu` runs torchrun,
    # which on a machine without CUDA gives two CPU processes on the gloo backend.
    cmd = [str(VENV_BIN / "accelerate"), "launch", "--multi_gpu", "--num_processes", "2", "--num_machines", "1"]
    cmd += ["--mixed_precision", "no", "--dynamo_backend", "no", *args]
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    except subprocess.TimeoutExpired as hung:
        # The probe's own watchdog should have fired first: show what the ranks last printed.
        stderr = hung.stderr.decode(errors="replace") if isinstance(hung.stderr, bytes) else hung.stderr or ""
        pytest.fail(f"accelerate launch hung for {timeout} s:\n{stderr[-5000:]}")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-5000:]
    return result


def test_two_process_training_keeps_ema_codebooks_identical_and_resumes(tiny_dataset, tmp_path):
    probe = os.path.join(os.path.dirname(__file__), "ddp_probe.py")
    out = tmp_path / "ddp"
    train = [
        probe,
        "--policy.type=qil",
        *TINY_POLICY_ARGS,
        "--policy.quantizer=ema",
        "--dataset.repo_id=local/qil_tiny",
        f"--dataset.root={tiny_dataset}",
        f"--output_dir={out}",
        "--steps=4",
        "--batch_size=4",
        "--save_freq=2",
        "--log_freq=1",
        "--num_workers=0",
        "--env_eval_freq=0",
        "--wandb.enable=false",
    ]
    accelerate(train, tmp_path)
    ranks = [torch.load(tmp_path / f"codebook_rank{r}.pt") for r in (0, 1)]
    assert not torch.equal(ranks[0], torch.zeros_like(ranks[0]))
    torch.testing.assert_close(ranks[0], ranks[1], atol=0, rtol=0)
    assert (out / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors").is_file()

    # Resume the 2-process run to a later step (the requested step count comes from the saved config).
    config = out / "checkpoints" / "000002" / "pretrained_model" / "train_config.json"
    (out / "checkpoints" / "last").unlink()
    (out / "checkpoints" / "last").symlink_to("000002")
    result = accelerate([probe, "--resume=true", f"--config_path={config}"], tmp_path)
    assert "step:4 " in result.stdout + result.stderr
    ranks = [torch.load(tmp_path / f"codebook_rank{r}.pt") for r in (0, 1)]
    torch.testing.assert_close(ranks[0], ranks[1], atol=0, rtol=0)

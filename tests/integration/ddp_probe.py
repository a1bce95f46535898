"""Runs LeRobot's real `lerobot-train` main under `accelerate launch`, and after every optimizer step writes
this rank's QIL codebook to `$QIL_PROBE_DIR/codebook_rank<r>.pt`, so a test can compare the ranks."""

import faulthandler
import os
import sys

import torch
from accelerate import Accelerator
from lerobot.scripts import lerobot_train

# A rank that hangs prints every thread's stack and exits, so the test fails with a stack instead of a timeout.
faulthandler.dump_traceback_later(240, exit=True)

_update_policy = lerobot_train.update_policy
_end_training = Accelerator.end_training


def update_and_dump(train_metrics, policy, batch, optimizer, *args, **kwargs):
    out = _update_policy(train_metrics, policy, batch, optimizer, *args, **kwargs)
    model = policy.module if hasattr(policy, "module") else policy
    rank = torch.distributed.get_rank() if torch.distributed.is_initialized() else 0
    torch.save(
        model.quantizer.codebook.detach().cpu(), os.path.join(os.environ["QIL_PROBE_DIR"], f"codebook_rank{rank}.pt")
    )
    return out


def end_training_and_exit(self):
    # Once in ~90 two-process runs here, and once in CI, a rank hung after this call, while `train()`'s locals
    # (the DDP model, the last users of the destroyed gloo group) were freed; pytorch/pytorch#75097 reports such
    # teardown hangs. Everything the tests check is written by now, so the probe leaves here.
    _end_training(self)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


lerobot_train.update_policy = update_and_dump
Accelerator.end_training = end_training_and_exit
sys.argv[0] = "lerobot-train"
lerobot_train.main()

"""Runs LeRobot's real `lerobot-train` main under `accelerate launch`, and after every optimizer step writes
this rank's QIL codebook to `$QIL_PROBE_DIR/codebook_rank<r>.pt`, so a test can compare the ranks."""

import os
import sys

import torch
from lerobot.scripts import lerobot_train

_update_policy = lerobot_train.update_policy


def update_and_dump(train_metrics, policy, batch, optimizer, *args, **kwargs):
    out = _update_policy(train_metrics, policy, batch, optimizer, *args, **kwargs)
    model = policy.module if hasattr(policy, "module") else policy
    rank = torch.distributed.get_rank() if torch.distributed.is_initialized() else 0
    torch.save(
        model.quantizer.codebook.detach().cpu(), os.path.join(os.environ["QIL_PROBE_DIR"], f"codebook_rank{rank}.pt")
    )
    return out


lerobot_train.update_policy = update_and_dump
sys.argv[0] = "lerobot-train"
lerobot_train.main()

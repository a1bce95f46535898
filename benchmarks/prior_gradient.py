"""How much of the observation encoder's training signal comes from QIL's prior-head loss.

The prior head's cross-entropy (`prior_weight`) trains the head and, through it, the observation encoder
that the decoder shares. With a collapsed latent (`kl_weight=10` on single-mode demos) the code it learns
to guess is that of a noise sample, which nothing in the observation predicts, so what it sends into the
encoder is noise for the decoder. For each checkpoint, on batches of its training data, this takes the
gradient of `QILPolicy.forward`'s loss on the encoder's parameters twice, with the checkpoint's
`prior_weight` and with 0, from the same seed (same noise, same dropout): the prior term's part is the
difference. Adam scales each parameter's step by its gradient's running RMS, so where the prior term
holds most of E[g^2] it shrinks the reconstruction's steps. Results in
`benchmarks/results/prior_gradient_<name>.{json,md}`.

    python benchmarks/prior_gradient.py --name ring_cpu_seed3 \
        --dataset benchmarks/runs/cpu-seed3/data/ringinsertion_v0 --checkpoint qil_4k=<pretrained_model> ...
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.utils.constants import ACTION
from measure import checkpoint_config, load_checkpoint, sample_frames
from torch import Tensor

HERE = Path(__file__).resolve().parent
# the modules between the observation and the encoder output, which the decoder and the prior head share
ENCODER = ("encoder.", "robot_state_input_proj.", "env_state_input_proj.", "prior_token.", "feature_pos_embed_1d.",
           "backbone.", "img_feat_input_proj.")  # fmt: skip


def split_gradient(policy, batch: dict, params: list[Tensor], seed: int) -> tuple[Tensor, Tensor, dict]:
    """(rest, prior, losses): the flattened gradient of the loss without the prior term, the prior term's,
    and the loss dict of the pass with the checkpoint's own `prior_weight`."""
    weight = policy.config.prior_weight
    grads, loss_dicts = [], []
    for w in (weight, 0.0):
        policy.config.prior_weight = w
        torch.manual_seed(seed)
        loss, loss_dict = policy.forward(batch)
        grads.append(torch.cat([g.flatten() for g in torch.autograd.grad(loss, params)]))
        loss_dicts.append(loss_dict)
    policy.config.prior_weight = weight
    total, rest = grads
    return rest, total - rest, loss_dicts[0]


def measure(checkpoint: str, root: str, batches: int, batch_size: int) -> dict:
    config = checkpoint_config(checkpoint)
    if config["type"] != "qil" or config["quantizer"] == "ema":
        raise SystemExit(f"{checkpoint}: needs a QIL checkpoint with a `vq` or `fsq` quantizer (an EMA codebook "
                         "updates in every training forward, so two passes would not see the same codes)")  # fmt: skip
    repo_id = f"local/{Path(root).name}"
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    ds = LeRobotDataset(
        repo_id, root=root, delta_timestamps={ACTION: [t / meta.fps for t in range(config["chunk_size"])]}
    )
    frames = sample_frames(ds, batches * batch_size)
    policy, pre, _ = load_checkpoint(checkpoint, {"device": "cpu"}, ds_meta=meta)
    policy.train()  # dropout and sampled latents, as in training
    params = [p for name, p in policy.model.named_parameters() if name.startswith(ENCODER)]
    rest, prior, losses = [], [], []
    for b in range(batches):
        batch = pre(torch.utils.data.default_collate(frames[b * batch_size : (b + 1) * batch_size]))
        g_rest, g_prior, loss_dict = split_gradient(policy, batch, params, seed=b)
        rest.append(g_rest)
        prior.append(g_prior)
        losses.append(loss_dict)
    rest, prior = torch.stack(rest), torch.stack(prior)  # (batches, n_params)
    share = prior.pow(2).mean(0) / (prior.pow(2).mean(0) + rest.pow(2).mean(0)).clamp_min(1e-30)
    return {
        "prior_weight": config["prior_weight"],
        "prior_loss": float(np.mean([d["prior_loss"] for d in losses])),
        "reconstruction_loss": float(np.mean([d["reconstruction_loss"] for d in losses])),
        "rest_grad_norm": float(rest.norm(dim=1).mean()),
        "prior_grad_norm": float(prior.norm(dim=1).mean()),
        "prior_share_median": float(share.median()),
        "prior_dominates_pct": 100 * float((share > 0.5).float().mean()),
        "encoder_params": int(share.numel()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--dataset", required=True, help="root of the checkpoints' training LeRobotDataset")
    parser.add_argument("--checkpoint", action="append", required=True, metavar="LABEL=PATH")
    parser.add_argument("--batches", type=int, default=8)
    parser.add_argument("--batch-size", type=int, default=64)
    args = parser.parse_args()
    rows = []
    for label, path in (item.split("=", 1) for item in args.checkpoint):
        rows.append({"checkpoint": label, **measure(path, args.dataset, args.batches, args.batch_size)})
    out = HERE / "results" / f"prior_gradient_{args.name}"
    dataset = str(Path(args.dataset).resolve().relative_to(HERE.parent))
    out.with_suffix(".json").write_text(json.dumps({**vars(args), "dataset": dataset, "rows": rows}, indent=1))
    lines = [
        f"# The prior term's part of the observation encoder's gradient ({args.batches} batches of "
        f"{args.batch_size}, `{dataset}`)",
        "",
        "Gradient norm: the mean over the batches of the L2 norm of the gradient on the encoder's parameters; share:",
        "the prior term's fraction of a parameter's E[g^2] (median over parameters, and where it is above one half).",
        "",
        "| checkpoint | prior_weight | prior loss | reconstruction loss | gradient norm without prior | of prior term "
        "| prior share, median | parameters where prior > half |",
        "|---|---|---|---|---|---|---|---|",
        *(
            f"| {r['checkpoint']} | {r['prior_weight']:g} | {r['prior_loss']:.2f} | {r['reconstruction_loss']:.3f} "
            f"| {r['rest_grad_norm']:.3f} | {r['prior_grad_norm']:.3f} | {r['prior_share_median']:.3f} "
            f"| {r['prior_dominates_pct']:.0f}% |"
            for r in rows
        ),
    ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

"""How far a checkpoint's predicted arm targets are from the expert's, in millimetres at the gripper.

Open loop, on recorded frames: for each frame the policy predicts a chunk from the recorded observation
and the first `--horizon` predicted joint targets are compared with the recorded ones after forward
kinematics of the grip site (MuJoCo, the env's own model). Frames of the training demos tell how well the
policy fits what it saw; frames of demos recorded with other seeds tell how well it generalises. Neither
involves the policy's own mistakes compounding, so a closed-loop failure on layouts whose frames fit to
~1 mm is a compounding problem, and one whose frames are ~1 cm off is a fitting problem.

"placing" frames are those whose carried object (RingInsertion's red ring, StackCubes' red cube) is lifted
and within 3 cm of its target's axis (the red stand, the green cube): the align, lower and release
phases. QIL predicts with its `prior` latent (no action history needed), ACT with its latent's mean, as
at deployment. "hold the state" is the reference that predicts no motion (every target = the current
joint state). "horizontal" leaves out the vertical error (the timing of a descent), which a peg forgives.
Results in `benchmarks/results/fit_error_<name>.{json,md}`.

    python benchmarks/fit_error.py --name ring_cpu --task RingInsertion-v0 \
        --dataset train=benchmarks/runs/cpu/data/ringinsertion_v0 \
        --checkpoint qil=<pretrained_model> --checkpoint act=<pretrained_model>

`--recorded-code` also decodes each QIL checkpoint with the code of the frame's recorded chunk (the
encoder's mean, quantized) instead of the prior head's guess, and counts the distinct codes both give: with
a latent that carries nothing about the chunk (posterior collapse) every chunk gets the same code, the
guess is always right and the two predictions are the same.

The held-out demos (`--heldout` episodes from `--heldout-seed`, past the benchmark's demo seeds 0-29) are
recorded once with `lerobot-panda-record` under `benchmarks/runs/heldout/`.
"""

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from lerobot_env_panda.kinematics import ArmIK
from measure import checkpoint_config, load_checkpoint, open_loop_predictor, record_expert_demos, sample_frames

HERE = Path(__file__).resolve().parent
ARM = slice(0, 7)
NEAR_M = 0.03
LIFTED_M = 0.02
PLACING = {"RingInsertion-v0": ("red_ring", "red_stand"), "StackCubes-v0": ("red_cube", "green_cube")}


def heldout_demos(task: str, episodes: int, seed: int) -> Path:
    root = HERE / "runs" / "heldout" / f"{task.lower().replace('-', '_')}_seed{seed}_n{episodes}"
    return root if root.exists() else record_expert_demos(root, task, episodes, seed, "state")


def placing(task: str, ds: LeRobotDataset, frames: list[dict]) -> np.ndarray:
    """(N,) bool: the carried object is lifted (2 cm above its lowest) and within NEAR_M of the target's axis."""
    if task not in PLACING:
        return np.zeros(len(frames), bool)
    carried, target = PLACING[task]
    names = list(ds.features[OBS_ENV_STATE]["names"])
    state = torch.stack([f[OBS_ENV_STATE] for f in frames]).numpy()
    xy = [names.index(f"{carried}_pos_{a}") for a in "xy"], [names.index(f"{target}_pos_{a}") for a in "xy"]
    height = state[:, names.index(f"{carried}_pos_z")]
    near = np.linalg.norm(state[:, xy[0]] - state[:, xy[1]], axis=1) < NEAR_M
    return near & (height > height.min() + LIFTED_M)


def predicted_targets(checkpoint: str, ds: LeRobotDataset, frames: list[dict], horizon: int) -> np.ndarray:
    """(N, horizon, 7) arm-joint targets the checkpoint predicts from each frame's observation (rad)."""
    observations, predict = open_loop_predictor(checkpoint, ds, frames)
    return predict(observations)[:, :horizon, ARM].numpy()


def recorded_code_targets(checkpoint: str, ds: LeRobotDataset, frames: list[dict], horizon: int):
    """QIL decoding the code of each frame's recorded chunk instead of its prior head's guess: the best a
    perfect prior could do. Returns the (N, horizon, 7) arm targets, and the (N,) recorded chunks' codes and
    prior head's guesses. Needs frames with a chunk_size-long `action` and its `action_is_pad`."""
    policy, pre, post = load_checkpoint(checkpoint, {"device": "cpu"}, ds_meta=ds.meta)
    policy.eval()
    keys = [k for k in frames[0] if k.startswith("observation.")] + [ACTION]
    n = policy.config.chunk_size
    raw = {k: torch.stack([f[k] for f in frames]) for k in keys}
    raw[ACTION] = raw[ACTION][:, :n]
    is_pad = torch.stack([f["action_is_pad"][:n] for f in frames])
    with torch.inference_mode():
        batch = pre({**raw, "task": [f["task"] for f in frames]})
        encoder_out, encoder_pos = policy.model.encode_observation(batch, policy._images(batch))
        recorded = policy.quantizer(policy.action_encoder(batch[ACTION], is_pad).z_c)
        guessed = policy.model.prior_logits(encoder_out).argmax(-1)
        latent = torch.cat([recorded.z_q, policy._style(batch, len(frames), encoded=None)], dim=-1)
        chunk = post(policy.model.decode(encoder_out, encoder_pos, latent))
    return chunk[:, :horizon, ARM].numpy(), recorded.indices.numpy(), guessed.numpy()


def held_state(frames: list[dict], horizon: int) -> np.ndarray:
    """(N, horizon, 7) the reference that predicts nothing: every target is the current joint state."""
    state = torch.stack([f[OBS_STATE][ARM] for f in frames]).numpy()
    return np.repeat(state[:, None], horizon, axis=1)


def grip_errors_mm(predicted: np.ndarray, frames: list[dict], ik: ArmIK) -> np.ndarray:
    """(N, horizon, 3) grip-site offset (mm, world x y z) of predicted from recorded targets (NaN where padded)."""
    horizon = predicted.shape[1]
    recorded = torch.stack([f[ACTION][:horizon] for f in frames])[..., ARM].numpy()  # (N, H, 7)
    is_pad = torch.stack([f["action_is_pad"][:horizon] for f in frames]).numpy()
    errors = np.full((*predicted.shape[:2], 3), np.nan)
    for i, j in zip(*np.nonzero(~is_pad), strict=True):
        errors[i, j] = 1000 * (ik.site_pose(predicted[i, j])[0] - ik.site_pose(recorded[i, j])[0])
    return errors


def error_stats(errors: np.ndarray) -> dict[str, float]:
    """Median and p90 (mm) of the 3-d and horizontal offsets in `errors` (..., 3), padded (NaN) steps left out."""
    offsets = errors.reshape(-1, 3)
    offsets = offsets[~np.isnan(offsets).any(axis=1)]
    e, horizontal = np.linalg.norm(offsets, axis=1), np.linalg.norm(offsets[:, :2], axis=1)
    return {
        "median_mm": float(np.median(e)),
        "p90_mm": float(np.percentile(e, 90)),
        "horizontal_median_mm": float(np.median(horizontal)),
        "horizontal_p90_mm": float(np.percentile(horizontal, 90)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--task", required=True, help="the panda task the datasets were recorded on")
    parser.add_argument("--dataset", action="append", required=True, metavar="LABEL=ROOT")
    parser.add_argument("--checkpoint", action="append", required=True, metavar="LABEL=PATH")
    parser.add_argument("--frames", type=int, default=600, help="frames drawn from each dataset")
    parser.add_argument("--horizon", type=int, default=5, help="first predicted steps compared")
    parser.add_argument("--heldout", type=int, default=10, help="held-out demos to record and compare on (0: none)")
    parser.add_argument("--heldout-seed", type=int, default=30)
    parser.add_argument(
        "--recorded-code",
        action="store_true",
        help="also decode each QIL checkpoint with the code of the recorded chunk (a perfect prior's guess)",
    )
    args = parser.parse_args()
    datasets = [item.split("=", 1) for item in args.dataset]
    if args.heldout:
        datasets.append(("heldout", str(heldout_demos(args.task, args.heldout, args.heldout_seed))))
    env = gym.make(f"lerobot_env_panda/{args.task}", task=args.task, obs_type="state")
    ik = ArmIK(env.unwrapped.model, rest_qpos=np.zeros(7))
    checkpoints = [item.split("=", 1) for item in args.checkpoint]
    configs = {path: checkpoint_config(path) for _, path in checkpoints}
    steps = max(args.horizon, *(config["chunk_size"] for config in configs.values()))  # recorded actions per frame
    rows, prior_codes = [], []
    for data_label, root in datasets:
        repo_id = f"local/{Path(root).name}"
        fps = LeRobotDatasetMetadata(repo_id, root=root).fps
        ds = LeRobotDataset(repo_id, root=root, delta_timestamps={ACTION: [t / fps for t in range(steps)]})
        frames = sample_frames(ds, args.frames)
        groups = {"all frames": np.ones(len(frames), bool), "placing": placing(args.task, ds, frames)}
        predictions = {"hold the state": held_state(frames, args.horizon)}
        codes = {}  # QIL checkpoint label -> (N,) recorded chunks' codes, (N,) its prior's guesses
        for ckpt_label, path in checkpoints:
            predictions[ckpt_label] = predicted_targets(path, ds, frames, args.horizon)
            if args.recorded_code and configs[path]["type"] == "qil":
                predicted, *codes[ckpt_label] = recorded_code_targets(path, ds, frames, args.horizon)
                predictions[f"{ckpt_label}, recorded chunk's code"] = predicted
        groups = {group: mask for group, mask in groups.items() if mask.any()}
        for ckpt_label, predicted in predictions.items():
            errors = grip_errors_mm(predicted, frames, ik)
            for group, mask in groups.items():
                labels = {"dataset": data_label, "checkpoint": ckpt_label, "frames": group, "n": int(mask.sum())}
                rows.append(labels | error_stats(errors[mask]))
        for ckpt_label, (recorded, guessed) in codes.items():
            for group, mask in groups.items():
                labels = {"dataset": data_label, "checkpoint": ckpt_label, "frames": group, "n": int(mask.sum())}
                used = {"recorded_codes": len(set(recorded[mask])), "guessed_codes": len(set(guessed[mask]))}
                prior_codes.append(labels | used | {"prior_hit_pct": 100 * float((recorded == guessed)[mask].mean())})
    env.close()
    out = HERE / "results" / f"fit_error_{args.name}"
    payload = {
        **vars(args),
        "dataset": [f"{label}={Path(root).resolve().relative_to(HERE.parent)}" for label, root in datasets],
    }
    out.with_suffix(".json").write_text(json.dumps({**payload, "rows": rows, "prior_codes": prior_codes}, indent=1))
    lines = [
        f"# Open-loop grip-site error of the first {args.horizon} predicted targets (mm): {args.task}",
        "",
        "| dataset | checkpoint | frames | n | median | p90 | horizontal median | horizontal p90 |",
        "|---|---|---|---|---|---|---|---|",
        *(
            f"| {r['dataset']} | {r['checkpoint']} | {r['frames']} | {r['n']} | {r['median_mm']:.1f} | "
            f"{r['p90_mm']:.1f} | {r['horizontal_median_mm']:.1f} | {r['horizontal_p90_mm']:.1f} |"
            for r in rows
        ),
    ]
    if prior_codes:
        lines += [
            "",
            "QIL's codes: how many distinct codes the frames' recorded chunks encode to (the encoder's means, as",
            "at deployment) and the prior head guesses, and how often the guess is the recorded chunk's code:",
            "",
            "| dataset | checkpoint | frames | n | recorded chunks' codes | prior's guesses | guess = recorded % |",
            "|---|---|---|---|---|---|---|",
            *(
                f"| {r['dataset']} | {r['checkpoint']} | {r['frames']} | {r['n']} | {r['recorded_codes']} | "
                f"{r['guessed_codes']} | {r['prior_hit_pct']:.0f} |"
                for r in prior_codes
            ),
        ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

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

`--every-code` decodes each QIL checkpoint with every code that training draws (the codes of sampled `z_c`
on the frames' recorded chunks, 1% of the draws or more) and reports how far apart their errors are: if
the decoder ignores its code, every code predicts the same targets and the code deployed does not matter.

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
from measure import (
    checkpoint_config,
    labelled,
    load_checkpoint,
    open_loop_predictor,
    record_expert_demos,
    sample_frames,
)

HERE = Path(__file__).resolve().parent
ARM = slice(0, 7)
NEAR_M = 0.03
LIFTED_M = 0.02
PLACING = {"RingInsertion-v0": ("red_ring", "red_stand"), "StackCubes-v0": ("red_cube", "green_cube")}


def heldout_demos(task: str, episodes: int, seed: int) -> Path:
    root = HERE / "runs" / "heldout" / f"{task.lower().replace('-', '_')}_seed{seed}_n{episodes}"
    return root if root.exists() else record_expert_demos(root, task, episodes, seed, "state")


def placing_mask(task: str, names: list[str], env_state: np.ndarray) -> np.ndarray:
    """(N,) bool over (N, dims) `environment_state` rows listed by `names`: the carried object is lifted
    (LIFTED_M above its lowest in these rows) and within NEAR_M of the target's axis."""
    if task not in PLACING:
        return np.zeros(len(env_state), bool)
    carried, target = PLACING[task]
    xy = [names.index(f"{carried}_pos_{a}") for a in "xy"], [names.index(f"{target}_pos_{a}") for a in "xy"]
    height = env_state[:, names.index(f"{carried}_pos_z")]
    near = np.linalg.norm(env_state[:, xy[0]] - env_state[:, xy[1]], axis=1) < NEAR_M
    return near & (height > height.min() + LIFTED_M)


def placing(task: str, ds: LeRobotDataset, frames: list[dict]) -> np.ndarray:
    """`placing_mask` of the sampled frames."""
    state = torch.stack([f[OBS_ENV_STATE] for f in frames]).numpy()
    return placing_mask(task, list(ds.features[OBS_ENV_STATE]["names"]), state)


def predicted_targets(checkpoint: str, ds: LeRobotDataset, frames: list[dict], horizon: int) -> np.ndarray:
    """(N, horizon, 7) arm-joint targets the checkpoint predicts from each frame's observation (rad)."""
    observations, predict = open_loop_predictor(checkpoint, ds, frames)
    return predict(observations)[:, :horizon, ARM].numpy()


class QILDecoder:
    """A QIL checkpoint with the frames' observations encoded once, decoding them with any codes."""

    def __init__(self, checkpoint: str, ds: LeRobotDataset, frames: list[dict]):
        """Needs frames with a chunk_size-long `action` and its `action_is_pad`."""
        self.policy, pre, self.post = load_checkpoint(checkpoint, {"device": "cpu"}, ds_meta=ds.meta)
        self.policy.eval()
        keys = [k for k in frames[0] if k.startswith("observation.")] + [ACTION]
        n = self.policy.config.chunk_size
        raw = {k: torch.stack([f[k] for f in frames]) for k in keys}
        raw[ACTION] = raw[ACTION][:, :n]
        self.is_pad = torch.stack([f["action_is_pad"][:n] for f in frames])
        with torch.inference_mode():
            self.batch = pre({**raw, "task": [f["task"] for f in frames]})
            self.encoded = self.policy.model.encode_observation(self.batch, self.policy._images(self.batch))
            self.guessed = self.policy.model.prior_logits(self.encoded[0]).argmax(-1)  # (N,)

    def recorded_codes(self, sample: bool = False) -> torch.Tensor:
        """(N,) codes of the recorded chunks: of the encoder's means, or (`sample`) of z_c drawn as in training."""
        self.policy.action_encoder.train(sample)
        with torch.inference_mode():
            codes = self.policy.quantizer(self.policy.action_encoder(self.batch[ACTION], self.is_pad).z_c).indices
        self.policy.action_encoder.eval()
        return codes

    def targets(self, codes: torch.Tensor, horizon: int) -> np.ndarray:
        """(N, horizon, 7) arm targets decoded with the (N,) `codes`."""
        with torch.inference_mode():
            z_q = self.policy.quantizer.codes(codes)
            latent = torch.cat([z_q, self.policy._style(self.batch, len(codes), encoded=None)], dim=-1)
            chunk = self.post(self.policy.model.decode(*self.encoded, latent))
        return chunk[:, :horizon, ARM].numpy()


def recorded_code_targets(decoder: QILDecoder, horizon: int):
    """QIL decoding the code of each frame's recorded chunk instead of its prior head's guess: the best a
    perfect prior could do. Returns the (N, horizon, 7) arm targets, and the (N,) recorded chunks' codes and
    prior head's guesses."""
    recorded = decoder.recorded_codes()
    return decoder.targets(recorded, horizon), recorded.numpy(), decoder.guessed.numpy()


def every_code_targets(decoder: QILDecoder, horizon: int, draws: int = 10, min_share: float = 0.01):
    """{code: (N, horizon, 7) arm targets with that code for every frame} for each code that `draws` training
    samples of z_c per frame pick at least `min_share` of the time, and the code the prior deploys most."""
    torch.manual_seed(0)
    drawn = torch.cat([decoder.recorded_codes(sample=True) for _ in range(draws)])
    share = torch.bincount(drawn, minlength=decoder.policy.config.num_codes) / len(drawn)
    codes = torch.nonzero(share >= min_share).flatten().tolist()
    deployed = int(torch.bincount(decoder.guessed).argmax())
    return {c: decoder.targets(torch.full_like(decoder.guessed, c), horizon) for c in codes}, deployed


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


def _mm(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--task", required=True, help="the panda task the datasets were recorded on")
    parser.add_argument("--dataset", action="append", required=True, type=labelled, metavar="LABEL=ROOT")
    parser.add_argument("--checkpoint", action="append", required=True, type=labelled, metavar="LABEL=PATH")
    parser.add_argument("--frames", type=int, default=600, help="frames drawn from each dataset")
    parser.add_argument("--horizon", type=int, default=5, help="first predicted steps compared")
    parser.add_argument("--heldout", type=int, default=10, help="held-out demos to record and compare on (0: none)")
    parser.add_argument("--heldout-seed", type=int, default=30)
    parser.add_argument(
        "--recorded-code",
        action="store_true",
        help="also decode each QIL checkpoint with the code of the recorded chunk (a perfect prior's guess)",
    )
    parser.add_argument(
        "--every-code",
        action="store_true",
        help="also decode each QIL checkpoint with every code training draws: does the code change the targets?",
    )
    args = parser.parse_args()
    datasets = list(args.dataset)
    if args.heldout:
        datasets.append(("heldout", str(heldout_demos(args.task, args.heldout, args.heldout_seed))))
    env = gym.make(f"lerobot_env_panda/{args.task}", task=args.task, obs_type="state")
    ik = ArmIK(env.unwrapped.model, rest_qpos=np.zeros(7))
    checkpoints = args.checkpoint
    configs = {path: checkpoint_config(path) for _, path in checkpoints}
    steps = max(args.horizon, *(config["chunk_size"] for config in configs.values()))  # recorded actions per frame
    rows, prior_codes, code_spread = [], [], []
    for data_label, root in datasets:
        repo_id = f"local/{Path(root).name}"
        fps = LeRobotDatasetMetadata(repo_id, root=root).fps
        ds = LeRobotDataset(repo_id, root=root, delta_timestamps={ACTION: [t / fps for t in range(steps)]})
        frames = sample_frames(ds, args.frames)
        groups = {"all frames": np.ones(len(frames), bool), "placing": placing(args.task, ds, frames)}
        predictions = {"hold the state": held_state(frames, args.horizon)}
        codes = {}  # QIL checkpoint label -> (N,) recorded chunks' codes, (N,) its prior's guesses
        groups = {group: mask for group, mask in groups.items() if mask.any()}
        for ckpt_label, path in checkpoints:
            if configs[path]["type"] != "qil" or not (args.recorded_code or args.every_code):
                predictions[ckpt_label] = predicted_targets(path, ds, frames, args.horizon)
                continue
            decoder = QILDecoder(path, ds, frames)  # its prior's guess is what `predict_action_chunk` decodes
            predictions[ckpt_label] = decoder.targets(decoder.guessed, args.horizon)
            if args.recorded_code:
                predicted, *codes[ckpt_label] = recorded_code_targets(decoder, args.horizon)
                predictions[f"{ckpt_label}, recorded chunk's code"] = predicted
            if args.every_code:
                per_code, deployed = every_code_targets(decoder, args.horizon)
                errors = {c: grip_errors_mm(t, frames, ik) for c, t in per_code.items()}  # once per code
                for group, mask in groups.items():
                    stats = {c: error_stats(e[mask]) for c, e in errors.items()}
                    medians = [s["horizontal_median_mm"] for s in stats.values()]
                    labels = {"dataset": data_label, "checkpoint": ckpt_label, "frames": group, "n": int(mask.sum())}
                    code_spread.append(
                        labels
                        | {"codes": len(stats), "deployed_code": deployed}
                        | {"deployed_mm": stats[deployed]["horizontal_median_mm"] if deployed in stats else None}
                        | {"min_mm": min(medians), "max_mm": max(medians)}
                    )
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
    out.with_suffix(".json").write_text(
        json.dumps({**payload, "rows": rows, "prior_codes": prior_codes, "code_spread": code_spread}, indent=1)
    )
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
    if code_spread:
        lines += [
            "",
            "QIL decoded with each code training draws (the same code for every frame): the horizontal median",
            "error with the code the prior deploys, and the smallest and largest over the drawn codes (mm):",
            "",
            "| dataset | checkpoint | frames | n | codes drawn | deployed code | deployed | best code | worst code |",
            "|---|---|---|---|---|---|---|---|---|",
            *(
                f"| {r['dataset']} | {r['checkpoint']} | {r['frames']} | {r['n']} | {r['codes']} | "
                f"{r['deployed_code']} | {_mm(r['deployed_mm'])} | {r['min_mm']:.1f} | {r['max_mm']:.1f} |"
                for r in code_spread
            ),
        ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

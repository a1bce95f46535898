"""Does a checkpoint steer a held ring back over the peg? Open loop, on the placing frames of demos.

RingInsertion's policies bring the ring over the peg some millimetres off its axis and lower it from
there ("Where RingInsertion fails", benchmarks/README.md). This probe asks whether they would correct
such an offset if they saw it. For each placing frame (the red ring lifted within 3 cm of the red peg's
axis, `fit_error.placing_mask`) the observation is moved as if the hand, the ring in its fingers, were
`--shift` mm off sideways (+x, -x, +y, -y): the arm joints by IK (`ArmIK`, pulled towards the recorded
joints), the red ring's position and its offset from the peg top by the same amount; its offset from
the grip and everything else stay. The checkpoint predicts a chunk from the moved observation and from
the recorded one, and **follow** is how much of the move the predicted grip targets keep, per chunk
step: their shift (forward kinematics) along the move over its length. 0 aims where the recorded
observation aimed, as the expert does (its placing targets depend on the ring's place in the fingers and
the peg only); 1 carries the move along, as holding the state would. Follow says how a checkpoint reacts
to an offset, not where it aims, so the probe also gives the **aim error**: how far the chunk's last grip
target is from the point that puts the ring over the peg's axis (the grip minus the ring's offset from
the peg top, horizontally; the same point for the moved observation), beside the expert's recorded
targets on the same frames. Results in `benchmarks/results/correction_gain_<name>.{json,md,png}`.

    python benchmarks/correction_gain.py --name ring_warp --dataset <30-demo root> \
        --checkpoint qil=<pretrained_model> --checkpoint act=<pretrained_model>
"""

import argparse
import json
from pathlib import Path

import gymnasium as gym
import matplotlib
import numpy as np
import torch
from fit_error import ARM, placing
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot_env_panda.kinematics import ArmIK
from measure import checkpoint_config, labelled, open_loop_predictor, record_expert_demos, sample_frames

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
TASK = "RingInsertion-v0"
DIRECTIONS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
MOVED = ("red_ring_pos", "red_ring_from_peg_top")  # environment_state entries that move with the hand
BIAS_STEP = 5  # the chunk step whose aim errors are broken down (fit_error.py's horizon)


def moved_observations(observations: dict, names: list[str], ik: ArmIK, move: np.ndarray) -> tuple[dict, float]:
    """`observations` with the hand and its ring moved by `move` (m, world x y), and the largest IK miss (m)."""
    state = observations[OBS_STATE].clone()
    env_state = observations[OBS_ENV_STATE].clone()
    miss = 0.0
    for i, q in enumerate(state[:, ARM].double().numpy()):
        pos, rot = ik.site_pose(q)
        goal = pos + np.array([*move, 0.0])
        ik.rest = q
        moved = ik.solve(q, goal, rot, iters=30, tol=1e-5)
        miss = max(miss, float(np.linalg.norm(ik.site_pose(moved)[0] - goal)))
        state[i, ARM] = torch.from_numpy(moved).to(state.dtype)
    for entry in MOVED:
        for axis, delta in zip("xy", move, strict=True):
            env_state[:, names.index(f"{entry}_{axis}")] += delta
    return {**observations, OBS_STATE: state, OBS_ENV_STATE: env_state}, miss


def grip_positions(targets: np.ndarray, ik: ArmIK) -> np.ndarray:
    """(N, chunk, 2) horizontal grip-site positions (m) of (N, chunk, 7) arm-joint targets."""
    return np.array([[ik.site_pose(q)[0][:2] for q in chunk] for chunk in targets])


def aim_points(observations: dict, names: list[str], ik: ArmIK) -> np.ndarray:
    """(N, 2) where the grip site puts the ring over the peg's axis: the grip minus the ring's offset from
    the peg top (m, world x y)."""
    offset = observations[OBS_ENV_STATE][:, [names.index(f"{MOVED[1]}_{a}") for a in "xy"]].double().numpy()
    grip = np.array([ik.site_pose(q)[0][:2] for q in observations[OBS_STATE][:, ARM].double().numpy()])
    return grip - offset


def follow(checkpoint: str, ds: LeRobotDataset, frames: list[dict], ik: ArmIK, shift: float) -> dict:
    """Per chunk step, the share of a `shift` (m) sideways move of hand and ring that the predicted grip
    targets keep (mean, 10th and 90th percentile over frames and directions), and the grip targets'
    distance from the aim point (mm, median), from the recorded and from the moved observations."""
    observations, predict = open_loop_predictor(checkpoint, ds, frames)
    names = list(ds.features[OBS_ENV_STATE]["names"])
    aim = aim_points(observations, names, ik)
    predicted = predict(observations)[..., ARM].double().numpy()
    base = grip_positions(predicted, ik)
    shares, moved_aims, misses = [], [], []
    for direction in DIRECTIONS:
        moved, miss = moved_observations(observations, names, ik, shift * direction)
        misses.append(miss)
        targets = grip_positions(predict(moved)[..., ARM].double().numpy(), ik)
        shares.append((targets - base) @ direction / shift)  # (N, chunk)
        moved_aims.append(np.linalg.norm(targets - aim[:, None], axis=-1))
    shares = np.concatenate(shares)
    return {
        "mean": shares.mean(axis=0).tolist(),
        "p10": np.percentile(shares, 10, axis=0).tolist(),
        "p90": np.percentile(shares, 90, axis=0).tolist(),
        "aim_error_mm": (1000 * np.median(np.linalg.norm(base - aim[:, None], axis=-1), axis=0)).tolist(),
        "moved_aim_error_mm": (1000 * np.median(np.concatenate(moved_aims), axis=0)).tolist(),
        "ik_miss_mm": 1000 * max(misses),
        **aim_breakdown(1000 * (base[:, BIAS_STEP - 1] - aim), frames, predicted[:, BIAS_STEP - 1]),
    }


def aim_breakdown(errors_mm: np.ndarray, frames: list[dict], predicted: np.ndarray) -> dict:
    """What the (N, 2) aim errors at BIAS_STEP are made of: their mean (one offset on every layout), the
    median size of each layout's (episode's) mean and the median scatter about it, and the mean error of
    each predicted arm joint (mrad) against the recorded targets of that step."""
    episodes = np.array([int(f["episode_index"]) for f in frames])
    layouts = {e: errors_mm[episodes == e] for e in np.unique(episodes)}
    recorded = torch.stack([f[ACTION][BIAS_STEP - 1, ARM] for f in frames]).double().numpy()
    return {
        "aim_bias_mm": errors_mm.mean(axis=0).tolist(),
        "layout_mean_mm": float(np.median([np.linalg.norm(e.mean(axis=0)) for e in layouts.values()])),
        "within_layout_mm": float(
            np.median(np.concatenate([np.linalg.norm(e - e.mean(0), axis=1) for e in layouts.values()]))
        ),
        "joint_bias_mrad": (1000 * (predicted - recorded).mean(axis=0)).tolist(),
    }


def expert_aim_error_mm(ds: LeRobotDataset, frames: list[dict], ik: ArmIK) -> list[float]:
    """Per chunk step, the median distance of the recorded grip targets from the aim point, mm."""
    names = list(ds.features[OBS_ENV_STATE]["names"])
    observations = {k: torch.stack([f[k] for f in frames]) for k in (OBS_STATE, OBS_ENV_STATE)}
    targets = grip_positions(torch.stack([f[ACTION][:, ARM] for f in frames]).double().numpy(), ik)
    aim = aim_points(observations, names, ik)
    return (1000 * np.median(np.linalg.norm(targets - aim[:, None], axis=-1), axis=0)).tolist()


def table_lines(name: str, shift_mm: float, results: dict[str, dict]) -> list[str]:
    """The markdown of `results` ({dataset label: {"frames", "expert_aim_error_mm", "checkpoints"}})."""
    steps = sorted({1, 5, 10, len(next(iter(results.values()))["expert_aim_error_mm"])})
    header = " | " + " | ".join(f"step {s}" for s in steps) + " |"
    rule = "|---|---|" + "---|" * len(steps)
    miss = max(r["ik_miss_mm"] for data in results.values() for r in data["checkpoints"].values())
    frames = ", ".join(f"{label}: {data['frames']}" for label, data in results.items())
    lines = [
        f"# Placing frames moved {shift_mm:g} mm sideways: does the chunk steer back?",
        "",
        f"`python benchmarks/correction_gain.py --name {name}`: placing frames ({frames}) x 4 directions "
        f"(IK miss at most {miss:.3f} mm).",
        "",
        "Follow, per chunk step (mean, with the 10th / 90th percentile): 0 steers back to the aim from the recorded "
        "observation (the expert), 1 keeps the move (holding the state).",
        "",
        "| layouts | checkpoint" + header,
        rule,
    ]
    for label, data in results.items():
        for ckpt, r in data["checkpoints"].items():
            cells = [f"{r['mean'][s - 1]:.2f} ({r['p10'][s - 1]:.2f} / {r['p90'][s - 1]:.2f})" for s in steps]
            lines.append(f"| {label} | {ckpt} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Aim error, per chunk step: the grip target's distance from the point that puts the ring over the peg's "
        "axis, mm (median), from the recorded / the moved observations.",
        "",
        "| layouts | targets" + header,
        rule,
    ]
    for label, data in results.items():
        expert = data["expert_aim_error_mm"]
        cells = [f"{expert[s - 1]:.1f}" for s in steps]
        lines.append(f"| {label} | the expert's, recorded | " + " | ".join(cells) + " |")
        for ckpt, r in data["checkpoints"].items():
            cells = [f"{r['aim_error_mm'][s - 1]:.1f} / {r['moved_aim_error_mm'][s - 1]:.1f}" for s in steps]
            lines.append(f"| {label} | {ckpt} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"The aim errors at step {BIAS_STEP}, from the recorded observations, broken down: their mean over all frames "
        "(x, y), the median size of a layout's (episode's) mean error, the median scatter about it, and each arm "
        "joint's mean error against the recorded targets (mrad).",
        "",
        "| layouts | checkpoint | mean error x, y mm | a layout's mean, mm | scatter within a layout, mm | "
        "joints 1-7 mean error, mrad |",
        "|---|---|---|---|---|---|",
    ]
    for label, data in results.items():
        for ckpt, r in data["checkpoints"].items():
            bias = ", ".join(f"{v:.1f}" for v in r["aim_bias_mm"])
            joints = " ".join(f"{v:.0f}" for v in r["joint_bias_mrad"])
            lines.append(
                f"| {label} | {ckpt} | {bias} | {r['layout_mean_mm']:.1f} | {r['within_layout_mm']:.1f} | {joints} |"
            )
    return lines


def write(name: str, shift_mm: float, results: dict[str, dict]) -> None:
    out = HERE / "results" / f"correction_gain_{name}"
    out.with_suffix(".json").write_text(json.dumps({"shift_mm": shift_mm, "datasets": results}, indent=2) + "\n")
    out.with_suffix(".md").write_text("\n".join(table_lines(name, shift_mm, results)) + "\n")
    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 3.5), sharey=True, squeeze=False)
    for ax, (label, data) in zip(axes[0], results.items(), strict=True):
        for ckpt, r in data["checkpoints"].items():
            x = np.arange(1, len(r["mean"]) + 1)
            ax.plot(x, r["mean"], label=ckpt)
            ax.fill_between(x, r["p10"], r["p90"], alpha=0.15)
        ax.axhline(0, color="k", lw=0.5)
        ax.set(xlabel="chunk step", title=f"{label}: {shift_mm:g} mm off")
    axes[0, 0].set_ylabel("share of the move kept")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


def probe(root: Path, checkpoints: list[tuple[str, str]], frames: int, chunk: int, ik: ArmIK, shift: float) -> dict:
    """Both measures of every checkpoint on the placing frames among `frames` drawn from the demos at `root`."""
    fps = LeRobotDatasetMetadata(f"local/{root.name}", root=root).fps
    ds = LeRobotDataset(f"local/{root.name}", root=root, delta_timestamps={ACTION: [t / fps for t in range(chunk)]})
    if f"{MOVED[1]}_x" not in ds.features[OBS_ENV_STATE]["names"]:
        raise SystemExit(f"error: {root} has no `{MOVED[1]}` entries: record it with the object offsets")
    drawn = sample_frames(ds, frames)
    drawn = [f for f, near in zip(drawn, placing(TASK, ds, drawn), strict=True) if near]
    results = {}
    for label, path in checkpoints:
        results[label] = follow(path, ds, drawn, ik, shift)
        print(root.name, label, " ".join(f"{v:.2f}" for v in results[label]["mean"]))
    return {"frames": len(drawn), "expert_aim_error_mm": expert_aim_error_mm(ds, drawn, ik), "checkpoints": results}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--dataset", type=Path, required=True, help="the checkpoints' demos (with offsets)")
    parser.add_argument("--checkpoint", action="append", required=True, type=labelled, metavar="LABEL=PATH")
    parser.add_argument("--frames", type=int, default=600, help="frames drawn, of which the placing ones are used")
    parser.add_argument("--shift", type=float, default=10.0, help="sideways move, mm")
    parser.add_argument("--heldout", type=int, default=10, help="also demos of this many new layouts (0: none)")
    parser.add_argument("--heldout-seed", type=int, default=30, help="their first seed (the demos used 0-29)")
    args = parser.parse_args()
    register_third_party_plugins()
    checkpoints = args.checkpoint
    chunks = {checkpoint_config(path)["chunk_size"] for _, path in checkpoints}
    if len(chunks) != 1:
        raise SystemExit(f"error: the checkpoints' chunk sizes differ ({sorted(chunks)}): their last steps would too")
    if not (args.dataset / "meta" / "info.json").is_file():
        raise SystemExit(f"error: {args.dataset} is not a LeRobotDataset root (no meta/info.json)")
    (chunk,) = chunks
    datasets = {"demo layouts": args.dataset}
    if args.heldout:
        root = HERE / "runs" / "heldout" / f"ringinsertion_v0_offsets_seed{args.heldout_seed}_n{args.heldout}"
        if not root.exists():
            record_expert_demos(root, TASK, args.heldout, args.heldout_seed, "state", object_offsets=True)
        datasets["new layouts"] = root
    env = gym.make(f"lerobot_env_panda/{TASK}", task=TASK, obs_type="state")
    ik = ArmIK(env.unwrapped.model, rest_qpos=np.zeros(7))
    shift = args.shift / 1000
    results = {label: probe(root, checkpoints, args.frames, chunk, ik, shift) for label, root in datasets.items()}
    write(args.name, args.shift, results)


if __name__ == "__main__":
    main()

"""Which objects a checkpoint's actions follow: move one object 1 cm in the observation, see the chunk move.

For a few hundred frames of the training dataset it shifts each object's observed x or y (the
`environment_state` dims named `<object>_pos_x` / `_pos_y`) by +-1 cm, predicts the action chunk again
and reports the mean absolute change of the arm-joint targets (mrad, over the chunk, the frames and the
four shifts). A scripted expert reacts only to the objects its task names; a policy that reacts as much
to a distractor has learned a spurious cue from too few demos. Results in
`benchmarks/results/input_sensitivity_<name>.{json,md}`.

    python benchmarks/input_sensitivity.py --name ring_cpu --dataset benchmarks/runs/cpu/data/ringinsertion_v0 \
        --checkpoint qil=<pretrained_model> --checkpoint act=<pretrained_model>
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import OBS_ENV_STATE
from measure import open_loop_predictor, sample_frames

HERE = Path(__file__).parent
SHIFT = 0.01  # m
ARM = slice(0, 7)


def object_dims(names: list[str]) -> dict[str, list[int]]:
    """`environment_state` dims of each object's horizontal position, by object name."""
    objects: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        obj, sep, axis = name.rpartition("_pos_")
        if sep and axis in ("x", "y"):
            objects.setdefault(obj, []).append(i)
    return objects


def sensitivity(checkpoint: str, ds: LeRobotDataset, frames: list[dict]) -> dict[str, float]:
    """Mean |change| of the predicted arm-joint chunk (mrad) per 1 cm shift of each object."""
    raw, predict = open_loop_predictor(checkpoint, ds, frames)

    def chunk(env_state: torch.Tensor) -> torch.Tensor:
        return predict({**raw, OBS_ENV_STATE: env_state})[..., ARM]  # (B, chunk, 7) rad

    base = chunk(raw[OBS_ENV_STATE])
    result = {}
    for obj, dims in object_dims(ds.features[OBS_ENV_STATE]["names"]).items():
        changes = []
        for dim in dims:
            for sign in (1.0, -1.0):
                shifted = raw[OBS_ENV_STATE].clone()
                shifted[:, dim] += sign * SHIFT
                changes.append(1000 * (chunk(shifted) - base).abs().mean().item())
        result[obj] = float(np.mean(changes))
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--dataset", required=True, help="root of the LeRobotDataset the checkpoints trained on")
    parser.add_argument("--checkpoint", action="append", required=True, metavar="LABEL=PATH")
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()
    root = Path(args.dataset)
    ds = LeRobotDataset(f"local/{root.name}", root=root)
    if OBS_ENV_STATE not in ds.features:
        raise SystemExit(f"{root} has no {OBS_ENV_STATE}: this probe shifts object positions in it")
    frames = sample_frames(ds, args.frames)
    checkpoints = dict(item.split("=", 1) for item in args.checkpoint)
    results = {label: sensitivity(path, ds, frames) for label, path in checkpoints.items()}
    out = HERE / "results" / f"input_sensitivity_{args.name}"
    payload = {"dataset": str(root), "frames": len(frames), "shift_m": SHIFT, "checkpoints": checkpoints}
    out.with_suffix(".json").write_text(json.dumps({**payload, "mrad_per_cm": results}, indent=1))
    objects = list(next(iter(results.values())))
    lines = [
        f"# Arm-joint change (mrad, mean over the chunk) per 1 cm shift of an object: `{root.name}`, "
        f"{len(frames)} frames",
        "",
        "| checkpoint | " + " | ".join(objects) + " |",
        "|---" * (len(objects) + 1) + "|",
        *(f"| {label} | " + " | ".join(f"{r[o]:.1f}" for o in objects) + " |" for label, r in results.items()),
    ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

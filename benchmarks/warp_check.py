"""How close a demo moved by `lerobot-panda-move-demos` is to the demo the expert records on the moved layout.

For each of the first `--layouts` demo seeds of `--task` it records the expert there, draws `--moves` new layouts
of the picked object and its goal (`moved_demos.draw_move`), records the expert on each (the same seed with the two
objects re-posed before the first step) and moves the first demo there. Per frame it compares the grip site
(forward kinematics) of the moved joint targets and recorded joints with the expert's, against the unmoved demo's.

    python benchmarks/warp_check.py --task RingInsertion-v0 --layouts 5 --moves 2

Results in `results/warp_check.{json,md,png}` (RingInsertion) or `results/warp_check_<task>.{json,md,png}`.
"""

import argparse
import json
from pathlib import Path

import matplotlib
import numpy as np
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from lerobot_env_panda.moved_demos import LAYOUTS, Move, Warp, draw_move
from lerobot_env_panda.moved_layouts import moved_env
from lerobot_env_panda.record import rollout
from lerobot_env_panda.tasks import TASKS
from tqdm import tqdm

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).parent
KEYS = {ACTION: "joint targets", OBS_STATE: "recorded joints"}


def expert_demo(
    seed: int, move: Move | None = None, task_name: str = "RingInsertion-v0"
) -> dict[str, np.ndarray] | None:
    """The expert's episode of `task_name` on layout `seed` (with offsets), the picked object and its goal moved by
    `move` before the first step; None if it fails there."""
    env = moved_env(task_name, move)
    try:
        frames, success = rollout(env.unwrapped, seed, 400)
    finally:
        env.close()
    if not success:
        return None
    return {k: np.array([f[k] for f in frames], dtype=np.float32) for k in (ACTION, OBS_STATE, OBS_ENV_STATE)}


def grip_mm(warp: Warp, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per frame, how far apart (mm) the grip site is at the arm joints of `a` and of `b` (frames, >= 7)."""
    site = [np.array([warp.ik.site_pose(q[:7])[0] for q in joints]) for joints in (a, b)]
    return 1000 * np.linalg.norm(site[0] - site[1], axis=1)


def yaw_off_deg(warp: Warp, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per frame, how far apart (deg, wrapped) the hand's yaw is at the arm joints of `a` and of `b`."""
    yaws = [
        np.array([np.arctan2(rot[1, 0], rot[0, 0]) for rot in (warp.ik.site_pose(q[:7])[1] for q in joints)])
        for joints in (a, b)
    ]
    return np.abs(np.rad2deg((yaws[0] - yaws[1] + np.pi) % (2 * np.pi) - np.pi))


def check(task: str, layouts: int, moves: int, seed: int = 0) -> dict:
    """The per-frame grip errors of every moved demo of `task`, and the expert failures on moved layouts."""
    names = list(TASKS[task].state_names(object_offsets=True))
    warp, rng = Warp(names), np.random.default_rng(seed)
    pairs, failed = [], 0
    for layout in tqdm(range(layouts), desc="layouts", unit="layout"):
        demo = expert_demo(layout, task_name=task)
        for _ in range(moves):
            move = draw_move(demo[OBS_ENV_STATE], names, rng)
            there = expert_demo(layout, move, task)
            if there is None or len(there[ACTION]) != len(demo[ACTION]):
                failed += 1
                continue
            copy, _ = warp(demo, move)
            errors = {k: grip_mm(warp, copy[k], there[k]).tolist() for k in KEYS}
            unmoved = {k: grip_mm(warp, demo[k], there[k]).tolist() for k in KEYS}
            sizes = {
                "pick_move_mm": 1000 * float(np.linalg.norm(move.pick)),
                "yaw_deg": float(np.rad2deg(move.yaw)),
                "goal_move_mm": 1000 * float(np.linalg.norm(move.goal)),
                "goal_yaw_deg": None if move.goal_yaw is None else float(np.rad2deg(move.goal_yaw)),
            }
            turns = {
                which: yaw_off_deg(warp, e[ACTION], there[ACTION]).tolist()
                for which, e in (("moved", copy), ("unmoved", demo))
            }
            pairs.append({"seed": layout, **sizes, "moved": errors, "unmoved": unmoved, "yaw_off_deg": turns})
    return {"task": task, "layouts": layouts, "moves": moves, "expert_failed_or_other_length": failed, "pairs": pairs}


def summary(result: dict) -> dict:
    def stats(values: list[float]) -> dict:
        return {q: float(np.percentile(values, p)) for q, p in (("median", 50), ("p95", 95), ("max", 100))}

    rows = {
        f"{which}, {KEYS[k]}, mm": stats([v for pair in result["pairs"] for v in pair[which][k]])
        for k in KEYS
        for which in ("moved", "unmoved")
    }
    for which in ("moved", "unmoved"):
        rows[f"{which}, joint targets' hand yaw, deg"] = stats(
            [v for p in result["pairs"] for v in p["yaw_off_deg"][which]]
        )
    return rows


def write(result: dict) -> None:
    task = result["task"]
    out = HERE / "results" / ("warp_check" if task == "RingInsertion-v0" else f"warp_check_{task}")
    rows = summary(result)
    out.with_suffix(".json").write_text(json.dumps({**result, "summary": rows}, indent=1))
    lines = [
        f"# {task} demos moved by lerobot-panda-move-demos against the expert's own demos on the moved layouts",
        "",
        f"{len(result['pairs'])} moved demos: demo seeds 0-{result['layouts'] - 1}, {result['moves']} drawn "
        f"layouts each (`python benchmarks/warp_check.py --task {task} --layouts {result['layouts']} "
        f"--moves {result['moves']}`); "
        f"the expert failed or took another length on {result['expert_failed_or_other_length']}. "
        "Per frame, the grip site's distance from the expert's (mm) and the hand's yaw off the expert's (deg).",
        "",
        "| frames of | median | p95 | max |",
        "|---|---|---|---|",
        *(f"| {name} | {s['median']:.2f} | {s['p95']:.2f} | {s['max']:.2f} |" for name, s in rows.items()),
    ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for k, colour in zip(KEYS, ("tab:blue", "tab:orange"), strict=True):
        curves = np.array([pair["moved"][k] for pair in result["pairs"]])
        ax.plot(np.median(curves, axis=0), color=colour, label=f"moved demo, {KEYS[k]}")
        unmoved = np.median([pair["unmoved"][k] for pair in result["pairs"]], axis=0)
        ax.plot(unmoved, color=colour, ls=":", label=f"unmoved demo, {KEYS[k]}")
    ax.set(xlabel="frame", ylabel="grip site off the expert's, mm (median)", yscale="symlog")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", choices=sorted(LAYOUTS), default="RingInsertion-v0", help="whose demos to move")
    parser.add_argument("--layouts", type=int, default=5, help="demo seeds 0..N-1")
    parser.add_argument("--moves", type=int, default=2, help="layouts drawn per demo")
    args = parser.parse_args()
    result = check(args.task, args.layouts, args.moves)
    write(result)
    print(json.dumps(summary(result), indent=1))


if __name__ == "__main__":
    main()

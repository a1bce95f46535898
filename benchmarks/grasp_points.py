"""Where a RingInsertion-v0 checkpoint closes its hand: on the ring, or where a demo's ring was?

Rolls each checkpoint out (the loop of `rollout.py`) on the evaluation layouts (seeds from 100000) and
records where the grip site is when the gripper is first commanded closed, against the red ring's
position then (the expert closes within 1 mm of it). It compares that point with where the red ring lay
in the demo whose first `environment_state` is nearest to the layout's (each entry scaled by its spread
over the 30 demos): a policy that replays that demo's reach instead of adapting it closes near the
demo's ring, not near the one in front of it.

Results in `results/grasp_points_<name>.{json,md,png}`.

    python benchmarks/grasp_points.py --name relative_4k --checkpoint runs/.../pretrained_model [...]
"""

import argparse
import json
from pathlib import Path

import gymnasium as gym
import matplotlib
import numpy as np
from lerobot.utils.import_utils import register_third_party_plugins

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

register_third_party_plugins()
from measure import CLOSED  # noqa: E402
from rollout import ensembled_overrides, roll_out_sets, steps  # noqa: E402

HERE = Path(__file__).parent
TASK = "RingInsertion-v0"
EVAL_SEED, DEMO_SEEDS = 100_000, 30


def first_states(seeds: range, sort_distractors: bool) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per seed: the first `environment_state` and the red ring's world position."""
    env = gym.make(f"lerobot_env_panda/{TASK}", obs_type="state", sort_distractors=sort_distractors)
    out = {}
    for seed in seeds:
        state = env.reset(seed=seed)[0]["environment_state"]
        out[seed] = (state, env.unwrapped.privileged_state()["ring_pos"])
    env.close()
    return out


def grasp(policy, pre, post, env, seed: int) -> dict:
    point, picked = None, False
    for action, info, state, _ in steps(policy, pre, post, env, seed):
        if point is None and action[-1] < CLOSED:
            point = {"grip": state["grip_pos"].tolist(), "ring": state["ring_pos"].tolist()}
        picked = info["subtasks"]["ring_picked"]
    return {"seed": seed, "picked": bool(picked), **(point or {})}


def analyse(episodes: list[dict], demos: dict, layouts: dict) -> list[dict]:
    demo_states = np.stack([s for s, _ in demos.values()])
    std = demo_states.std(0) + 1e-9
    rows = []
    for e in episodes:
        if "grip" not in e:
            rows.append({"seed": e["seed"], "picked": e["picked"], "closed": False})
            continue
        state, _ = layouts[e["seed"]]
        nearest = list(demos)[int(np.argmin(np.linalg.norm((demo_states - state) / std, axis=1)))]
        grip = np.array(e["grip"][:2])
        rows.append(
            {
                "seed": e["seed"],
                "picked": e["picked"],
                "closed": True,
                "nearest_demo": nearest,
                "grip_xy": grip.tolist(),
                "ring_xy": e["ring"][:2],
                "from_ring_mm": 1000 * float(np.linalg.norm(grip - e["ring"][:2])),
                "from_demo_ring_mm": 1000 * float(np.linalg.norm(grip - demos[nearest][1][:2])),
                "demo_ring_from_ring_mm": 1000 * float(np.linalg.norm(demos[nearest][1][:2] - e["ring"][:2])),
            }
        )
    return rows


def _median(rows: list[dict], key: str) -> float | None:
    return float(np.median([r[key] for r in rows])) if rows else None


def summary(rows: list[dict]) -> dict:
    out = {}
    for name, group in (
        ("picked", [r for r in rows if r["picked"]]),
        ("not picked", [r for r in rows if not r["picked"]]),
    ):
        closed = [r for r in group if r["closed"]]
        out[name] = {
            "episodes": len(group),
            "closed": len(closed),
            **{
                f"{key}_median": _median(closed, key)
                for key in ("from_ring_mm", "from_demo_ring_mm", "demo_ring_from_ring_mm")
            },
            "nearer_the_demo_ring": sum(r["from_demo_ring_mm"] < r["from_ring_mm"] for r in closed),
        }
    return out


def markdown(result: dict) -> str:
    lines = [f"# {TASK}: where the hand closes, against the ring and the nearest demo's ring", ""]
    lines.append(
        "Distances in the table plane (mm, medians) at the first closing command. Nearest demo: the demo layout "
        "whose first environment_state is nearest (entries scaled by their spread over the 30 demos). "
        "Ensembled, QIL `prior`."
    )
    lines += ["", "| checkpoint | episodes | closed | hand from the ring | hand from the demo's ring | "
              "demo's ring from the ring | nearer the demo's ring |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    fmt = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    for checkpoint, entry in result["checkpoints"].items():
        for name, s in entry["summary"].items():
            lines.append(
                f"| `{checkpoint.split('runs/')[-1]}` {name} | {s['episodes']} | {s['closed']} | "
                f"{fmt(s['from_ring_mm_median'])} | {fmt(s['from_demo_ring_mm_median'])} | "
                f"{fmt(s['demo_ring_from_ring_mm_median'])} | {s['nearer_the_demo_ring']} / {s['closed']} |"
            )
    return "\n".join(lines) + "\n"


def plot(out: Path, result: dict, demos: dict) -> None:
    entries = list(result["checkpoints"].items())
    fig, axes = plt.subplots(1, len(entries), figsize=(5 * len(entries), 3.6), squeeze=False)
    demo_rings = np.array([ring[:2] for _, ring in demos.values()])
    for ax, (checkpoint, entry) in zip(axes[0], entries, strict=True):
        ax.scatter(*demo_rings.T, marker="s", s=14, c="grey", label="demo rings")
        for r in (r for r in entry["rows"] if r["closed"]):
            colour = "tab:green" if r["picked"] else "tab:red"
            ax.plot(*np.array([r["ring_xy"], r["grip_xy"]]).T, color=colour, lw=0.8)
            ax.scatter(*r["grip_xy"], marker="x", s=16, color=colour)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{checkpoint.split('runs/')[-1][:48]}\nring -> hand at closing (red: not picked)", fontsize=7)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--checkpoint", nargs="+", required=True, help="pretrained_model directories")
    parser.add_argument("--episodes", type=int, default=50, help="evaluation layouts, seeds from 100000")
    parser.add_argument(
        "--sort-distractors", action="store_true", help="the checkpoints saw the env's sort_distractors"
    )
    args = parser.parse_args()
    demos = first_states(range(DEMO_SEEDS), args.sort_distractors)
    layouts = first_states(range(EVAL_SEED, EVAL_SEED + args.episodes), args.sort_distractors)
    result = {"checkpoints": {}}
    for checkpoint in args.checkpoint:
        overrides = ensembled_overrides(checkpoint)
        sets = {"layouts": list(layouts)}
        episodes = roll_out_sets(checkpoint, TASK, grasp, sets, overrides, sort_distractors=args.sort_distractors)
        rows = analyse(episodes["layouts"], demos, layouts)
        result["checkpoints"][checkpoint] = {"overrides": overrides, "summary": summary(rows), "rows": rows}
    out = HERE / "results" / f"grasp_points_{args.name}"
    out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    print(markdown(result))
    out.with_suffix(".md").write_text(markdown(result))
    plot(out, result, demos)


if __name__ == "__main__":
    main()

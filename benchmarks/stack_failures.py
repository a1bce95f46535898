"""Where a StackCubes-v0 checkpoint fails: on the demos' own layouts vs on unseen ones.

Rolls the checkpoint out in a hand-written loop (LeRobot's `make_policy` + processors, as
`examples/5_control_loop.py`) and classifies every episode from the simulator state:

- `stacked`: success;
- `on top, off-centre`: released on the green cube but more than 1.5 cm off its centre;
- `fell off`: released too far off, the red cube ended on the table;
- `not grasped`: the red cube was never lifted in the fingers.

It also records how far (cm) the red cube's centre was from the green one's, horizontally, at release
(the first step after the grasp with an open-gripper command while the cube is still high). Results in
`benchmarks/results/stack_failures_<name>.{json,md,png}`.

    python benchmarks/stack_failures.py --checkpoint outputs/demo/train/checkpoints/last/pretrained_model
"""

import argparse
import collections
import json
from pathlib import Path

import matplotlib
import numpy as np
from lerobot.utils.import_utils import register_third_party_plugins

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

register_third_party_plugins()
from lerobot_env_panda.tasks.stack_cubes import BASE_HALF, PICK_HALF  # noqa: E402
from rollout import roll_out_sets, steps  # noqa: E402

HERE = Path(__file__).parent
TASK = "StackCubes-v0"
OUTCOMES = ("stacked", "on top, off-centre", "fell off", "not grasped")
LIFTED_Z = PICK_HALF + 0.02  # red cube centre 2 cm off the table: still in the air when the gripper opens
ON_TOP_Z = 2 * BASE_HALF + PICK_HALF - 0.01  # red cube centre within 1 cm of resting on the green cube


def rollout(policy, pre, post, env, seed: int) -> dict:
    release_offset, info, state = None, {}, {}
    for action, info, state, _ in steps(policy, pre, post, env, seed):
        lifted = state["pick_pos"][2] > LIFTED_Z
        if release_offset is None and info["subtasks"]["cube_grasped"] and action[-1] > 0.5 and lifted:
            release_offset = 100 * float(np.linalg.norm(state["pick_pos"][:2] - state["base_pos"][:2]))
    if info["is_success"]:
        outcome = "stacked"
    elif not info["subtasks"]["cube_grasped"]:
        outcome = "not grasped"
    else:
        outcome = "on top, off-centre" if state["pick_pos"][2] > ON_TOP_Z else "fell off"
    return {"seed": seed, "outcome": outcome, "release_offset_cm": release_offset}


def _cm(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def summary(episodes: list[dict]) -> dict:
    counts = collections.Counter(e["outcome"] for e in episodes)
    offsets = [e["release_offset_cm"] for e in episodes if e["release_offset_cm"] is not None]
    return {
        "episodes": len(episodes),
        "outcomes": {o: counts[o] for o in OUTCOMES},
        "release_offset_cm_median": float(np.median(offsets)) if offsets else None,
        "release_offset_cm_p90": float(np.percentile(offsets, 90)) if offsets else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--name", default="demo", help="suffix of the results files")
    parser.add_argument("--demo-seeds", type=int, default=30, help="the demos used seeds 0..N-1")
    parser.add_argument("--unseen-episodes", type=int, default=50, help="unseen seeds from 100000")
    args = parser.parse_args()
    sets = {"demo layouts": range(args.demo_seeds), "unseen layouts": range(100_000, 100_000 + args.unseen_episodes)}
    episodes = roll_out_sets(args.checkpoint, TASK, rollout, sets)
    summaries = {name: summary(eps) for name, eps in episodes.items()}
    result = {"checkpoint": args.checkpoint, "summary": summaries, "episodes": episodes}
    out = HERE / "results" / f"stack_failures_{args.name}"
    out.with_suffix(".json").write_text(json.dumps(result, indent=1))

    lines = [f"# StackCubes-v0 failure modes: `{args.checkpoint}`", "", "| layouts | episodes | "]
    lines[-1] += " | ".join(OUTCOMES) + " | release offset cm median / p90 |"
    lines.append("|---" * (len(OUTCOMES) + 3) + "|")
    for name, s in summaries.items():
        cells = " | ".join(str(s["outcomes"][o]) for o in OUTCOMES)
        lines.append(
            f"| {name} | {s['episodes']} | {cells} | "
            f"{_cm(s['release_offset_cm_median'])} / {_cm(s['release_offset_cm_p90'])} |"
        )
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))

    fig, ax = plt.subplots(figsize=(6, 3.2))
    for name, eps in episodes.items():
        offsets = [e["release_offset_cm"] for e in eps if e["release_offset_cm"] is not None]
        ax.hist(offsets, bins=np.arange(0, 6.25, 0.25), alpha=0.6, label=name)
    ax.axvline(1.5, color="k", ls="--", lw=1, label="success tolerance (1.5 cm)")
    ax.set_xlabel("red-green centre distance at release (cm)")
    ax.set_ylabel("episodes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


if __name__ == "__main__":
    main()

"""Rings not picked where the demos rarely go: RingInsertion-v0's hard corner against the number of demos.

`ring_arrangements.py` found the rings not picked on the same few evaluation layouts in nearly every run,
most with the red ring in the middle slot, on the robot's side of its row (y < 0.15 m) and turned clockwise
(yaw < 0): a corner of the layouts that 2 of the first 30 demo layouts show and 7 of the first 100. This
reads every cached RingInsertion evaluation on the 50 evaluation layouts (lerobot-eval's per-episode max
reward; QIL's `prior` mode or ACT; the plain expert's demos) and counts the rings not picked in that corner
and elsewhere, per profile and per demo set (seeds 0-29, 0-99, 1171-1200, the 30 consecutive seeds of
0-2999 with the most corner layouts, profile `cpu-4k-ring-corner`, and the 30 seeds `spread_demos.py`
chose to lie near every layout, `cpu-4k-ring-spread`); nothing is rolled out. `cpu-4k` and
`cpu-100demos-ring` differ in the number of demos only. It also asks whether distance to the demos
predicts the misses: per demo set, the share not picked among the evaluation layouts nearer and
farther than the median from their nearest demo (`spread_demos.features`: the red ring's and stand's
poses in jitter units), and the correlation over the 50 layouts of that distance with the share of the
set's runs that miss the layout.

    python benchmarks/pick_coverage.py

Results in `results/pick_coverage.{json,md,png}`.
"""

import json

import gymnasium as gym
import matplotlib
import numpy as np
from profiles import PROFILES
from ring_arrangements import EVAL_SEED, HERE, TASK, cached_evaluations, layout
from spread_demos import features, nearest_demo

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

EPISODES = 50
# the demo seeds of every RingInsertion profile on the plain expert's demos: consecutive ones first
DEMO_SETS = sorted(
    {p.demo_layouts for p in PROFILES.values() if TASK in p.tasks and not p.perturb_waypoints},
    key=lambda seeds: (seeds != tuple(range(seeds[0], seeds[0] + len(seeds))), seeds[0], len(seeds)),
)


def set_name(seeds: tuple[int, ...]) -> str:
    if seeds == tuple(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return f"{len(seeds)} listed ({seeds[0]}, ..., {seeds[-1]})"


def in_corner(pose: dict) -> bool:
    """The red ring in the middle slot, on the robot's side of its row, turned clockwise."""
    return pose["slot"] == 1 and pose["y"] < 0.15 and pose["yaw_deg"] < 0


def coverage() -> dict:
    env = gym.make(f"lerobot_env_panda/{TASK}", obs_type="state")
    seeds = {s for demos in DEMO_SETS for s in demos} | set(range(EVAL_SEED, EVAL_SEED + EPISODES))
    corner = {s: in_corner(layout(s, env)[1]) for s in sorted(seeds)}
    env.close()
    inside = [s - EVAL_SEED for s in range(EVAL_SEED, EVAL_SEED + EPISODES) if corner[s]]
    outside = [i for i in range(EPISODES) if i not in inside]
    rows, totals = [], {}
    evaluation = features(range(EVAL_SEED, EVAL_SEED + EPISODES))
    for demos in DEMO_SETS:
        name, by_profile = set_name(demos), cached_evaluations(EPISODES, demos, by_profile=True)
        if not by_profile:
            continue
        mine = [
            {
                "profile": profile,
                "demos": name,
                "runs": len(runs),
                "corner_not_picked": sum(run[i] for run in runs for i in inside),
                "elsewhere_not_picked": sum(run[i] for run in runs for i in outside),
            }
            for profile, runs in sorted(by_profile.items())
        ]
        rows += mine
        runs = sum(r["runs"] for r in mine)
        missed = np.mean([run for runs_ in by_profile.values() for run in runs_], axis=0)
        distance = nearest_demo(demos, evaluation)
        near = distance <= np.median(distance)
        totals[name] = {
            "runs": runs,
            "demo_layouts_in_corner": sum(corner[s] for s in demos),
            "corner": sum(r["corner_not_picked"] for r in mine) / (runs * len(inside)),
            "elsewhere": sum(r["elsewhere_not_picked"] for r in mine) / (runs * len(outside)),
            "near_half": float(missed[near].mean()),
            "far_half": float(missed[~near].mean()),
            "distance_correlation": float(np.corrcoef(distance, missed)[0, 1]),
        }
    return {
        "corner_layouts": [EVAL_SEED + i for i in inside],
        "n_elsewhere": len(outside),
        "rows": rows,
        "totals": totals,
    }


def markdown(result: dict) -> str:
    n_in, n_out = len(result["corner_layouts"]), result["n_elsewhere"]
    lines = [f"# {TASK}: rings not picked in the red ring's hard corner, per demo set", ""]
    lines.append(
        f"Corner: the red ring in the middle slot, y < 0.15 m, yaw < 0 ({n_in} of the {n_in + n_out} evaluation "
        f"layouts: {', '.join(map(str, result['corner_layouts']))}). Not picked: the share of (run, layout) episodes."
    )
    lines += [
        "",
        "Nearer / farther half: the evaluation layouts nearer / farther than the median from their nearest demo "
        "(red ring's and stand's poses in jitter units); r: the correlation over the 50 layouts of that distance "
        "with the share of runs that miss the layout.",
    ]
    lines += ["", "| demo seeds | runs | demo layouts in the corner | not picked, corner | not picked, elsewhere "]
    lines[-1] += "| not picked, nearer half | farther half | r |"
    lines.append("|---|---|---|---|---|---|---|---|")
    for n, t in result["totals"].items():
        shares = f"{100 * t['corner']:.0f}% | {100 * t['elsewhere']:.0f}%"
        by_distance = f"{100 * t['near_half']:.0f}% | {100 * t['far_half']:.0f}% | {t['distance_correlation']:.2f}"
        lines.append(f"| {n} | {t['runs']} | {t['demo_layouts_in_corner']} | {shares} | {by_distance} |")
    lines += ["", "Per profile (episodes not picked, summed over its runs):", ""]
    lines += [f"| profile | demo seeds | runs | corner (of {n_in} per run) | elsewhere (of {n_out} per run) |"]
    lines.append("|---|---|---|---|---|")
    for r in result["rows"]:
        counts = f"{r['corner_not_picked']} | {r['elsewhere_not_picked']}"
        lines.append(f"| `{r['profile']}` | {r['demos']} | {r['runs']} | {counts} |")
    return "\n".join(lines) + "\n"


def plot(path, result: dict) -> None:
    totals = result["totals"]
    x = np.arange(len(totals))
    fig, ax = plt.subplots(figsize=(5, 3.2))
    for i, (where, label) in enumerate((("corner", "hard corner"), ("elsewhere", "elsewhere"))):
        ax.bar(x + (i - 0.5) * 0.38, [100 * t[where] for t in totals.values()], 0.38, label=label)
    ax.set_xticks(
        x, [f"seeds {n}\n{t['demo_layouts_in_corner']} in corner, {t['runs']} runs" for n, t in totals.items()]
    )
    ax.set_ylabel("episodes not picked (%)")
    ax.set_title("RingInsertion: ring not picked, by where the red ring lies", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    result = coverage()
    out = HERE / "results" / "pick_coverage"
    out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    out.with_suffix(".md").write_text(markdown(result))
    plot(out.with_suffix(".png"), result)
    print(markdown(result))


if __name__ == "__main__":
    main()

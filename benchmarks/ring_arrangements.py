"""Which RingInsertion-v0 layouts the policies fail to pick, and why: the rings' colour arrangement.

A layout puts the three rings in three slots (`RING_SLOTS_X`), colours shuffled, so the rings come in 6
arrangements (the slots of the red, green and blue ring); the 30 demo layouts (seeds 0-29) show each of
them 3-7 times. The expert ignores the green and blue rings; a policy that reads them may not.

- Without `--checkpoint`: every cached RingInsertion evaluation under `runs/` made on the 30 demo layouts
  (lerobot-eval's per-episode max reward: 0 means the ring was never picked; QIL's `prior` mode, one per
  run) counted per evaluation layout (seeds from 100000) and per arrangement, the runs whose observations
  sort the distractors by position (`sort_distractors`) apart from the rest; runs on the perturbed
  expert's demos (`perturb_waypoints`) are left out, as another expert's data.
- `--checkpoint C [C ...] --arrangement R G B`: each checkpoint rolled out (the loop of `rollout.py`) twice on
  the evaluation layouts of that arrangement: as observed, and with the green and blue rings' entries of
  `environment_state` swapped, the simulator untouched, so the policy is shown the other arrangement with
  the red ring in the same slot.

Results in `results/ring_arrangements_<name>.{json,md,png}`.

    python benchmarks/ring_arrangements.py --name cpu
    python benchmarks/ring_arrangements.py --name swap --arrangement 1 0 2 --checkpoint runs/.../pretrained_model
"""

import argparse
import collections
import json
from pathlib import Path

import gymnasium as gym
import matplotlib
import numpy as np
from lerobot.utils.import_utils import register_third_party_plugins

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

register_third_party_plugins()
from lerobot_env_panda.tasks.ring_insertion import RING_SLOTS_X, RingInsertion  # noqa: E402
from profiles import PROFILES  # noqa: E402
from rollout import ensembled_overrides, roll_out_sets, steps  # noqa: E402

HERE = Path(__file__).parent
TASK = "RingInsertion-v0"
EVAL_SEED, DEMO_SEEDS = 100_000, 30
RINGS = RingInsertion.distractor_groups[0]  # the green and the blue ring's (x, y) in environment_state


def layout(seed: int, env: gym.Env) -> tuple[tuple[int, int, int], dict]:
    """The layout of `seed`: the slots (0 nearest the robot) of the red, green and blue ring, and the red
    ring's slot, y (m) and yaw (deg, modulo the ring's 30 deg symmetry)."""
    state = env.reset(seed=seed)[0]["environment_state"]
    xs = (state[0], state[RINGS[0]][0], state[RINGS[1]][0])
    slots = tuple(int(np.argmin(np.abs(np.array(RING_SLOTS_X) - x))) for x in xs)
    return slots, {"slot": slots[0], "y": round(float(state[1]), 3), "yaw_deg": round(float(np.degrees(state[3])), 1)}


def cached_evaluations(
    episodes: int, demos: tuple[int, ...] = tuple(range(DEMO_SEEDS)), by_profile: bool = False
) -> dict[str, list]:
    """Per observation layout ('by colour' / 'by position'), or per profile if `by_profile`, each cached run's
    not-picked flags per episode, over the runs trained on the plain expert's demos of the seeds `demos`."""
    runs, trainings = collections.defaultdict(list), set()
    for result in sorted((HERE / "runs").glob(f"*/{TASK}/*/result.json")):
        profile = PROFILES.get(result.parts[-4])
        if profile is None or profile.demo_layouts != demos:
            continue
        # runs that trained on other layouts too (DAgger's new layouts, demos moved to new layouts) are left out
        if profile.perturb_waypoints or profile.warp_copies or "--new-layouts" in " ".join(profile.recovery_args):
            continue
        run = json.loads(result.read_text())
        evals = run.get("eval", {})
        ev = evals.get("prior") or evals.get("default")
        if not ev or ev.get("first_seed") != EVAL_SEED or len(ev["max_reward"]) < episodes:
            continue
        training = json.dumps(run.get("train"), sort_keys=True)
        if training in trainings:  # one training copied into a second profile's cache (`cpu-kl10` into `cpu-4k`)
            continue
        trainings.add(training)
        key = profile.name if by_profile else "by position" if profile.sort_distractors else "by colour"
        runs[key].append([r < 1 for r in ev["max_reward"][:episodes]])
    return runs


def pick_table(episodes: int) -> dict:
    env = gym.make(f"lerobot_env_panda/{TASK}", obs_type="state")
    seen = {s: layout(s, env) for s in [*range(DEMO_SEEDS), *range(EVAL_SEED, EVAL_SEED + episodes)]}
    env.close()
    arrangements, poses = {s: a for s, (a, _) in seen.items()}, {s: p for s, (_, p) in seen.items()}
    demos = collections.Counter(arrangements[s] for s in range(DEMO_SEEDS))
    layouts = {s: a for s, a in arrangements.items() if s >= EVAL_SEED}
    runs = cached_evaluations(episodes)
    if not runs:
        raise SystemExit(f"no cached {TASK} evaluation of {episodes} episodes from seed {EVAL_SEED} under runs/")
    rows = []
    for arr in sorted(set(layouts.values())):
        seeds = [s for s, a in layouts.items() if a == arr]
        row = {"arrangement": arr, "demo_layouts": demos[arr], "eval_layouts": len(seeds)}
        for key, flags in runs.items():
            missed = [sum(run[s - EVAL_SEED] for run in flags) for s in seeds]
            row[key] = {"runs": len(flags), "not_picked": sum(missed) / (len(flags) * len(seeds))}
        rows.append(row)
    per_layout = {key: {s: sum(run[s - EVAL_SEED] for run in flags) for s in layouts} for key, flags in runs.items()}
    return {
        "rows": rows,
        "per_layout_not_picked": per_layout,
        "runs": {k: len(v) for k, v in runs.items()},
        "arrangements": arrangements,
        "red_ring": poses,
    }


def swap_episode(policy, pre, post, env, seed: int) -> dict:
    def swapped(obs: dict) -> dict:
        state = obs["environment_state"]
        state[RINGS[0]], state[RINGS[1]] = state[RINGS[1]].copy(), state[RINGS[0]].copy()
        return obs

    out = {"seed": seed}
    for name, observe in (("as observed", None), ("rings swapped", swapped)):
        *_, (_, info, _, _) = steps(policy, pre, post, env, seed, observe)  # the last step's info
        out[name] = {"picked": bool(info["subtasks"]["ring_picked"]), "inserted": bool(info["is_success"])}
    return out


def swap_test(checkpoints: list[str], arr: tuple[int, ...], episodes: int) -> dict:
    env = gym.make(f"lerobot_env_panda/{TASK}", obs_type="state")
    seeds = [EVAL_SEED + i for i in range(episodes) if layout(EVAL_SEED + i, env)[0] == arr]
    env.close()
    results = {}
    for checkpoint in checkpoints:
        overrides = ensembled_overrides(checkpoint)
        results[checkpoint] = roll_out_sets(checkpoint, TASK, swap_episode, {"layouts": seeds}, overrides)["layouts"]
    return {"arrangement": arr, "seeds": seeds, "checkpoints": results}


def markdown(result: dict) -> str:
    if "swap" in result:
        return swap_markdown(result["swap"])
    table = result["picks"]
    keys = [k for k in ("by colour", "by position") if k in table["runs"]]
    lines = [f"# {TASK}: rings not picked, per colour arrangement of the rings", ""]
    runs = ", ".join(f"{k}: {table['runs'][k]} runs" for k in keys)
    lines.append(
        "Arrangement: the slots (0 nearest the robot) of the red, green and blue ring. Not picked: the share of "
        f"(run, layout) episodes, over the cached lerobot-eval runs on the 30 demo layouts ({runs}; QIL's `prior`)."
    )
    lines += [
        "",
        "| arrangement | demo layouts | evaluation layouts | " + " | ".join(f"not picked, {k}" for k in keys) + " |",
    ]
    lines.append("|---" * (3 + len(keys)) + "|")
    for row in table["rows"]:
        cells = " | ".join(f"{100 * row[k]['not_picked']:.0f}%" for k in keys)
        lines.append(f"| {row['arrangement']} | {row['demo_layouts']} | {row['eval_layouts']} | {cells} |")
    for key in keys:
        worst = sorted(table["per_layout_not_picked"][key].items(), key=lambda kv: -kv[1])
        n = table["runs"][key]
        lines += [
            "",
            f"Layouts not picked in at least half the runs ({key}): "
            + (", ".join(f"{s} ({m}/{n})" for s, m in worst if m * 2 >= n) or "none"),
        ]
    lines += ["", "The red ring per layout (slot, y in m, yaw in deg) and its arrangement, demos first:", ""]
    lines += ["| layout | arrangement | slot | y | yaw | not picked, " + " / ".join(keys) + " |", "|---" * 6 + "|"]
    for seed, pose in sorted(
        table["red_ring"].items(), key=lambda kv: (kv[1]["slot"], int(kv[0]) >= EVAL_SEED, kv[1]["y"])
    ):
        missed = " / ".join(
            f"{table['per_layout_not_picked'][k][seed]}/{table['runs'][k]}"
            if seed in table["per_layout_not_picked"][k]
            else "demo"
            for k in keys
        )
        arr = tuple(table["arrangements"][seed])
        lines.append(f"| {seed} | {arr} | {pose['slot']} | {pose['y']:.3f} | {pose['yaw_deg']:+.1f} | {missed} |")
    return "\n".join(lines) + "\n"


def swap_markdown(swap: dict) -> str:
    lines = [
        f"# {TASK}: shown with the green and blue rings swapped: arrangement {tuple(swap['arrangement'])}",
        "",
    ]
    lines.append(
        f"The {len(swap['seeds'])} evaluation layouts of that arrangement ({', '.join(map(str, swap['seeds']))}), "
        "each rolled out as observed and with the green and blue rings' environment_state entries swapped "
        "(the simulator untouched); ensembled, QIL `prior`."
    )
    lines += [
        "",
        "| checkpoint | picked as observed | picked, swapped | inserted as observed | inserted, swapped |",
    ]
    lines.append("|---|---|---|---|---|")
    for checkpoint, eps in swap["checkpoints"].items():
        counts = [
            sum(e[view][what] for e in eps)
            for what in ("picked", "inserted")
            for view in ("as observed", "rings swapped")
        ]
        cells = " | ".join(f"{c} / {len(eps)}" for c in counts)
        lines.append(f"| `{checkpoint.split('runs/')[-1]}` | {cells} |")
    return "\n".join(lines) + "\n"


def plot(out: Path, table: dict) -> None:
    keys = [k for k in ("by colour", "by position") if k in table["runs"]]
    rows = table["rows"]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7, 3.4))
    width = 0.8 / len(keys)
    for i, key in enumerate(keys):
        values = [100 * r[key]["not_picked"] for r in rows]
        ax.bar(x + (i - (len(keys) - 1) / 2) * width, values, width, label=f"{key} ({table['runs'][key]} runs)")
    ax.set_xticks(
        x, [f"{r['arrangement']}\n{r['demo_layouts']} demos, {r['eval_layouts']} eval" for r in rows], fontsize=8
    )
    ax.set_ylabel("episodes not picked (%)")
    ax.set_title("RingInsertion: ring not picked, per (red, green, blue) ring slots", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--episodes", type=int, default=50, help="evaluation layouts, seeds from 100000")
    parser.add_argument("--checkpoint", nargs="*", default=[], help="pretrained_model directories for the swap test")
    parser.add_argument("--arrangement", type=int, nargs=3, metavar=("RED", "GREEN", "BLUE"), default=(1, 0, 2))
    args = parser.parse_args()
    if sorted(args.arrangement) != [0, 1, 2]:
        parser.error(f"--arrangement {args.arrangement} must give each of the slots 0, 1, 2 once")
    out = HERE / "results" / f"ring_arrangements_{args.name}"
    if args.checkpoint:
        result = {"swap": swap_test(args.checkpoint, tuple(args.arrangement), args.episodes)}
    else:
        result = {"picks": pick_table(args.episodes)}
        plot(out, result["picks"])
    out.with_suffix(".json").write_text(json.dumps(result, indent=1, default=str))
    print(markdown(result))
    out.with_suffix(".md").write_text(markdown(result))


if __name__ == "__main__":
    main()

"""Success of one policy on one task across profiles that differ in one setting, seed by seed.

    python benchmarks/compare_profiles.py --name demo_prior_weight --task StackCubes-v0 \
        --profiles cpu-demo cpu-demo-pw1

Reads the finished runs each profile's own report holds (`runs/<profile>/<task>/<policy>_seed*/result.json`,
with the seeds it pools from `seeds_from` and ACT's from `act_from`); nothing is trained. `<profile>@<step>`
reads those runs' checkpoints at that step instead, as `steps_curve.py` evaluated them
(`<policy>_seed*/curve/eval_<step>_<variant>.json`, the variant that is the profile's own execution; QIL in its
default latent mode), so a shorter profile can be set beside a longer one's early checkpoints. Writes
`results/compare_<name>.{json,md,png}`: each profile's QIL arguments (with any shared argument that differs
from the first profile's), each latent mode's success per training seed, their mean and std, the episodes
each later profile's run succeeds on alone and the first profile's run alone (same training seed and
latent mode, or the first profile's first mode; exact McNemar p), and a plot with one dot per seed.
"""

import argparse
import json
import statistics
import sys

import matplotlib
from profiles import PROFILES
from report import SUBTASKS, discordant, first_subtask_done, per_seed_rate
from run_benchmark import HERE, finished, planned_runs, run_path
from steps_curve import VARIANTS

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def profile_spec(spec: str) -> str:
    """`<profile>` or `<profile>@<step>` (argparse type): the profile must exist and the step be a number."""
    name, at, step = spec.partition("@")
    if name not in PROFILES or (at and not step.isdigit()):
        raise argparse.ArgumentTypeError(f"{spec!r} is not a profile (or profile@step) of {sorted(PROFILES)}")
    return spec


def finished_runs(spec: str, task: str, policy: str) -> list[dict]:
    """The finished runs the profile's own report holds (its seeds, ACT's from `act_from`, pooled `seeds_from`),
    or with `@<step>` their steps_curve evaluations at that step, as {"seed", "eval": {mode: episodes}}."""
    name, _, step = spec.partition("@")
    profile = PROFILES[name]
    runs = planned_runs(profile, [task], [policy])
    if not step:
        return [r for run in runs if (r := finished(*run))]
    variant = next((v for v, overrides in VARIANTS.items() if overrides == profile.eval_overrides), None)
    if variant is None:
        sys.exit(f"profile {name!r} evaluates with {profile.eval_overrides}, which no steps_curve.py variant is")
    latent = [a.removeprefix("--policy.latent_source=") for a in profile.qil_args if "latent_source=" in a]
    mode = "default" if policy == "act" else (latent or ["prior"])[-1]
    paths = {run[3]: run_path(*run) / "curve" / f"eval_{int(step)}_{variant}.json" for run in runs}
    return [{"seed": seed, "eval": {mode: json.loads(p.read_text())}} for seed, p in paths.items() if p.is_file()]


def rows(profiles: list[str], task: str, policy: str) -> list[dict]:
    """One row per (profile, latent mode) with each finished seed's success and first-subtask rate (%), and
    per seed shared with the first profile, the episodes only it / only the first profile succeeds on."""
    out, episodes_of = [], {}
    base = PROFILES[profiles[0].partition("@")[0]].shared_args
    for name in profiles:
        profile = PROFILES[name.partition("@")[0]]
        args = [*(profile.qil_args if policy == "qil" else ()), *(a for a in profile.shared_args if a not in base)]
        results = finished_runs(name, task, policy)
        if not results:
            sys.exit(f"profile {name!r} has no finished {policy} run on {task}")
        seeds = [r["seed"] for r in results]
        for mode in results[0]["eval"]:
            evals = [r["eval"][mode] for r in results]
            episodes = [list(zip(e["success"], e["max_reward"], strict=True)) for e in evals]
            success = dict(zip(seeds, per_seed_rate(episodes, lambda e: e[0]), strict=True))
            first = dict(zip(seeds, per_seed_rate(episodes, first_subtask_done), strict=True))
            episodes_of[name, mode] = {seed: e["success"] for seed, e in zip(seeds, evals, strict=True)}
            base_mode = mode if (profiles[0], mode) in episodes_of else next(iter(episodes_of))[1]
            base_episodes = episodes_of[profiles[0], base_mode]
            paired = {
                s: discordant(e, base_episodes[s]) for s, e in episodes_of[name, mode].items() if s in base_episodes
            }
            out.append(
                {
                    "profile": name,
                    "args": args,
                    "mode": mode,
                    "success_pct_per_seed": success,
                    f"{SUBTASKS[task][0]}_pct_per_seed": first,
                    "success_pct_mean": statistics.mean(success.values()),
                    "success_pct_std": statistics.stdev(success.values()) if len(success) > 1 else None,
                    "only_here_only_first_p_per_seed": {} if name == profiles[0] else paired,
                }
            )
    return out


def markdown(table: list[dict], task: str, policy: str) -> str:
    first = SUBTASKS[task][0]
    lines = [
        f"### {policy.upper()} on {task}: success per training seed",
        "",
        f"| profile | arguments | latent | success % per seed | mean ± std | {first} % per seed | "
        f"succeeded only here / only in `{table[0]['profile']}` (McNemar p), per seed |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table:
        seeds = ", ".join(f"{s}: {v:.0f}" for s, v in row["success_pct_per_seed"].items())
        grasped = ", ".join(f"{v:.0f}" for v in row[f"{first}_pct_per_seed"].values())
        std = "" if row["success_pct_std"] is None else f" ± {row['success_pct_std']:.0f}"
        args = " ".join(a.removeprefix("--policy.") for a in row["args"]) or "-"
        mean = f"{row['success_pct_mean']:.0f}{std}"
        paired = row["only_here_only_first_p_per_seed"].items()
        versus = ", ".join(f"{s}: {a} / {b} ({p:.2g})" for s, (a, b, p) in paired) or "-"
        lines.append(f"| `{row['profile']}` | {args} | {row['mode']} | {seeds} | {mean} | {grasped} | {versus} |")
    return "\n".join(lines) + "\n"


def seed_labels(per_seed: dict) -> dict:
    """{success %: label} with the seeds at one rate in one label ("seeds 1, 2"), so tied dots do not print
    their labels over each other."""
    by_value: dict = {}
    for seed, value in sorted(per_seed.items()):
        by_value.setdefault(value, []).append(str(seed))
    return {v: ("seed " if len(s) == 1 else "seeds ") + ", ".join(s) for v, s in by_value.items()}


def figure(table: list[dict], path, title: str) -> None:
    """One column per (profile, mode): a dot per training seed (labelled) and a bar at their mean."""
    fig, ax = plt.subplots(figsize=(1.6 * len(table) + 1.5, 3.6))
    for x, row in enumerate(table):
        ax.bar(x, row["success_pct_mean"], 0.6, alpha=0.35)
        for value, label in seed_labels(row["success_pct_per_seed"]).items():
            ax.plot(x, value, "ko", ms=4)
            ax.annotate(label, (x, value), xytext=(6, -3), textcoords="offset points", fontsize=7)
    ax.set_xticks(range(len(table)), [f"{r['profile']}\n{r['mode']}" for r in table], fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel("success %")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--task", required=True, choices=sorted(SUBTASKS))
    parser.add_argument("--profiles", nargs="+", required=True, type=profile_spec, help="<profile>[@<step>]")
    parser.add_argument("--policy", default="qil", choices=("act", "qil"))
    args = parser.parse_args()
    table = rows(args.profiles, args.task, args.policy)
    out = HERE / "results" / f"compare_{args.name}"
    payload = {"task": args.task, "policy": args.policy, "rows": table}
    out.with_suffix(".json").write_text(json.dumps(payload, indent=1))
    out.with_suffix(".md").write_text(markdown(table, args.task, args.policy))
    figure(table, out.with_suffix(".png"), f"{args.policy.upper()} on {args.task}, profiles side by side")
    print(out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()

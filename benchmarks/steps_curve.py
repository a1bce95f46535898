"""Success vs training steps, chunked vs temporally ensembled execution, QIL beside ACT.

    python benchmarks/steps_curve.py --profile cpu --task StackCubes-v0 [--policies qil] [--variants ensemble]
        [--seed 2]

Evaluates every checkpoint of the profile's training runs (one every `save_freq` steps; trained by
`make bench` through lerobot-train, or here if it has not run yet) with lerobot-eval on the profile's
evaluation seeds in two ways: `chunks` (each chunk's `n_action_steps` executed open loop) and `ensemble`
(a new chunk every step, overlapping chunks averaged: ACT's temporal ensembling with its paper's
coefficient 0.01). QIL runs at its default `latent_source`. Each evaluation is cached beside its run
(`benchmarks/runs/<profile>/<task>/<policy>_seed<seed>/curve/`), so an interrupted run resumes; results
go to `benchmarks/results/steps_curve_<profile>_<task>.{json,md,png}` (`..._seed<seed>` for a training seed other
than the profile's first), keeping the rows of the policies and executions not evaluated this time.
"""

import argparse
import json
from dataclasses import replace
from functools import partial
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from profiles import PROFILES  # noqa: E402
from report import _rate  # noqa: E402
from run_benchmark import (  # noqa: E402
    HERE,
    POLICIES,
    cached,
    check_seeds,
    evaluate,
    machine,
    record_demos,
    run_path,
    train,
)

VARIANTS = {
    "chunks": {},
    "ensemble": {"n_action_steps": 1, "temporal_ensemble_coeff": 0.01},
}


def curve(profile, task: str, policy: str, seed: int, data: Path, variants: list[str]) -> list[dict]:
    train(profile, task, policy, seed, data)
    run_dir = run_path(profile, task, policy, seed)
    points = []
    for step in range(profile.save_freq, profile.steps + 1, profile.save_freq):
        checkpoint = run_dir / "train" / "checkpoints" / f"{step:06d}" / "pretrained_model"
        for variant in variants:
            overrides = VARIANTS[variant]
            out = run_dir / "curve" / f"eval_{step}_{variant}"
            # the variant replaces the profile's own execution setting, whatever that is
            run = partial(evaluate, replace(profile, eval_overrides=overrides), task, checkpoint, out, {})
            pct, se = _rate([cached(out.with_suffix(".json"), run)["success"]], bool)  # one run: binomial s.e.
            points.append({"policy": policy, "variant": variant, "step": step, "success_pct": pct, "se_pct": se})
    return points


def merged(path: Path, points: list[dict]) -> list[dict]:
    """`points` with those already in `path` of the (policy, execution) pairs they lack, so that a run of one
    policy keeps the other's rows; in policy, execution and step order."""
    fresh = {(p["policy"], p["variant"]) for p in points}
    kept = json.loads(path.read_text())["points"] if path.is_file() else []
    kept = [p for p in kept if (p["policy"], p["variant"]) not in fresh]
    order = {"policy": list(POLICIES), "variant": list(VARIANTS)}
    return sorted(kept + points, key=lambda p: (*(order[k].index(p[k]) for k in order), p["step"]))


def markdown(profile, task: str, seed: int, points: list[dict], machine_info: dict) -> str:
    chunked = next(a for a in profile.shared_args if a.startswith("--policy.n_action_steps="))
    step_list = sorted({p["step"] for p in points})
    lines = [
        f"### Success vs training steps: `{profile.name}` profile, {task}, {profile.n_demos} demos, "
        f"batch {profile.batch_size}, training seed {seed}, {profile.eval_episodes} eval episodes",
        "",
        f"Machine: {machine_info['cores']} cores, {machine_info['memory_gb']} GB, {machine_info['cpu']}. "
        f"`chunks`: {chunked.removeprefix('--policy.')}; "
        "`ensemble`: n_action_steps=1, temporal_ensemble_coeff=0.01. Success % ± binomial s.e.",
        "",
        "| policy | execution | " + " | ".join(f"{s} steps" for s in step_list) + " |",
        "|---|---|" + "---|" * len(step_list),
    ]
    for policy in dict.fromkeys(p["policy"] for p in points):
        for variant in dict.fromkeys(p["variant"] for p in points):
            row = {p["step"]: p for p in points if p["policy"] == policy and p["variant"] == variant}
            cells = [f"{row[s]['success_pct']:.0f} ± {row[s]['se_pct']:.0f}" for s in step_list]
            lines.append(f"| {policy} | {variant} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(points: list[dict], path: Path, title: str) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    for policy in dict.fromkeys(p["policy"] for p in points):
        for variant, style in zip(VARIANTS, ("-", "--"), strict=True):
            row = [p for p in points if p["policy"] == policy and p["variant"] == variant]  # in step order
            if not row:
                continue
            x = [p["step"] for p in row]
            y = [p["success_pct"] for p in row]
            line = ax.plot(x, y, style, marker="o", label=f"{policy} ({variant})")[0]
            low = [p["success_pct"] - p["se_pct"] for p in row]
            high = [p["success_pct"] + p["se_pct"] for p in row]
            ax.fill_between(x, low, high, color=line.get_color(), alpha=0.15)
    ax.set_xlabel("training steps")
    ax.set_ylabel("success %")
    ax.set_ylim(0, 100)
    ax.set_title(title, fontsize=9)  # long profile names overflow the default size
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", choices=sorted(PROFILES), default="cpu")
    parser.add_argument("--task", default="StackCubes-v0")
    parser.add_argument("--policies", nargs="*", choices=POLICIES, default=POLICIES)
    parser.add_argument("--variants", nargs="*", choices=VARIANTS, default=list(VARIANTS), help="executions to run")
    parser.add_argument("--seed", type=int, help="training seed (default: the profile's first)")
    args = parser.parse_args()
    profile = PROFILES[args.profile]
    seed = profile.train_seeds[0] if args.seed is None else args.seed
    check_seeds(profile, [seed])
    if args.task not in profile.tasks:
        parser.error(f"task {args.task!r} is not in profile {profile.name!r}: {profile.tasks}")
    if not profile.save_freq or profile.steps % profile.save_freq:
        parser.error(f"profile {profile.name!r} keeps no checkpoints to compare (save_freq={profile.save_freq})")
    data = record_demos(profile, args.task)
    points = [p for policy in args.policies for p in curve(profile, args.task, policy, seed, data, args.variants)]
    suffix = "" if seed == profile.train_seeds[0] else f"_seed{seed}"  # the first seed's files keep their names
    out = HERE / "results" / f"steps_curve_{profile.name}_{args.task}{suffix}"
    info = machine()
    points = merged(out.with_suffix(".json"), points)
    out.with_suffix(".json").write_text(json.dumps({"machine": info, "points": points}, indent=1))
    out.with_suffix(".md").write_text(markdown(profile, args.task, seed, points, info))
    figure(points, out.with_suffix(".png"), f"{args.task}, {profile.name} profile, training seed {seed}")
    print(out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()

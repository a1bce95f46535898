"""The first steps of QIL's training with other `prior_weight` values, beside a profile's own two runs.

Trains QIL with each `--prior-weights` value for `--steps` steps through lerobot-train (the profile's
settings, seed and data; in `runs/<profile>-early/`), then tabulates the reconstruction loss (ACT: its L1
loss) and QIL's prior loss averaged over windows of steps, from those logs and from the logs of the
profile's trained QIL and ACT runs. Same seed, so step 1 is the same batch and weights in every QIL run.
Results in `benchmarks/results/early_loss_<profile>.{json,md}`.

    python benchmarks/early_loss.py --profile cpu-pixels --prior-weights 0.01
"""

import argparse
import json
import re
from dataclasses import replace

from measure import last_checkpoint, train_log
from profiles import _QIL_VQ, PROFILES
from run_benchmark import HERE, run_path, train_one, training_data


def windows(steps: int) -> list[tuple[int, int]]:
    """Step 1, then windows a tenth of the run wide around its quarter, half and three quarters, and its
    last tenth: for 200 steps (1, 1), (41, 60), (91, 110), (141, 160), (181, 200)."""
    width = max(steps // 10, 1)
    middle = [(c - width // 2 + 1, c - width // 2 + width) for c in (steps // 4, steps // 2, 3 * steps // 4)]
    return [(1, 1), *middle, (steps - width + 1, steps)]


def window_means(log: str, key: str, spans: list[tuple[int, int]]) -> dict[str, float]:
    """Mean of `key` logged at the steps of each span (steps are logged every step: --log_freq=1)."""
    values = {int(s): float(v) for s, v in re.findall(rf"step:(\d+) .*?{key}:([0-9.]+)", log)}
    means = {}
    for lo, hi in spans:
        window = [values[s] for s in range(lo, hi + 1) if s in values]
        if window:
            means[f"{lo}-{hi}"] = round(sum(window) / len(window), 3)
    return means


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", required=True, choices=sorted(PROFILES))
    parser.add_argument("--prior-weights", nargs="+", type=float, required=True)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    profile = PROFILES[args.profile]
    task, seed = profile.tasks[0], profile.train_seeds[0]
    data = training_data(profile, task)
    logs = {}
    for policy in ("qil", "act"):
        log = train_log(run_path(profile, task, policy, seed) / "train")
        if log.is_file():
            logs[f"{policy} (the profile's run)"] = (policy, log)
    for weight in args.prior_weights:
        out = HERE / "runs" / f"{profile.name}-early" / f"prior_weight_{weight:g}"
        if last_checkpoint(out) is None:  # its only checkpoint is the last step's: a cut-off run starts again
            early = replace(profile, steps=args.steps, qil_args=(*_QIL_VQ, f"--policy.prior_weight={weight:g}"))
            train_one(early, "qil", seed, data, out)
        logs[f"qil, prior_weight {weight:g}"] = ("qil", train_log(out))
    rows, spans = [], windows(args.steps)
    for label, (policy, log) in logs.items():
        text = log.read_text()
        reconstruction = window_means(text, "l1_loss" if policy == "act" else "reconstruction_loss", spans)
        prior = window_means(text, "prior_loss", spans) if policy == "qil" else {}
        rows.append({"run": label, "reconstruction": reconstruction, "prior": prior})
    out = HERE / "results" / f"early_loss_{profile.name}"
    out.with_suffix(".json").write_text(json.dumps({"profile": profile.name, "task": task, "rows": rows}, indent=1))
    cols = [f"{lo}-{hi}" for lo, hi in spans]
    md = [
        f"# First {args.steps} steps: `{profile.name}` profile, {task}, seed {seed}",
        "",
        "Mean loss over each window of steps (reconstruction: QIL's L1 reconstruction loss, ACT's L1 loss).",
        "",
        "| run | loss | " + " | ".join(f"steps {c}" for c in cols) + " |",
        "|---|---|" + "---|" * len(cols),
    ]
    for row in rows:
        for kind in ("reconstruction", "prior"):
            if row[kind]:
                md.append(f"| {row['run']} | {kind} | " + " | ".join(str(row[kind].get(c, "-")) for c in cols) + " |")
    out.with_suffix(".md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()

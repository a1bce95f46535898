"""The cost of the quantizer: QIL vs LeRobot's ACT with the same dataset and sizes.

For each benchmark profile given (default: `cpu` and `cpu-pixels`), records its demos of `--task`
(StackCubes-v0 unless named; cached, shared with `run_benchmark.py`), runs lerobot-train for `--steps` steps
per policy, alternating ACT and QIL `--repeats` times (never two at once), and reports parameters, median
train step time, peak RSS, checkpoint size, `select_action` latency (QIL in both latent modes, the policies
taking turns) and QIL / ACT ratios. Writes `benchmarks/results/policy_cost.{json,md}` (`policy_cost_<name>`
with `--name`).

    OMP_NUM_THREADS=1 python benchmarks/policy_cost.py --steps 60 --repeats 2
"""

import argparse
import json
import os
import statistics
from dataclasses import replace

from measure import select_action_latency
from profiles import PROFILES
from run_benchmark import HERE, machine, record_demos, train_one


def measure_profile(name: str, steps: int, repeats: int, task: str = "StackCubes-v0") -> list[dict]:
    """Train ACT, QIL, ACT, QIL, ... (`repeats` runs each) and time `select_action` with the policies taking turns.

    The machine's speed drifts by tens of percent between consecutive runs, so each figure is the median over
    the alternating repeats, never one run against another.
    """
    profile = PROFILES[name]
    data = record_demos(profile, task)
    short = replace(profile, steps=steps)
    runs_dir = HERE / "runs" / "policy_cost" / name
    trains = {"act": [], "qil": []}
    for repeat in range(repeats):
        for policy in trains:
            trains[policy].append(train_one(short, policy, 1, data, runs_dir / f"{policy}_{repeat}"))
    checkpoint = {p: runs_dir / f"{p}_0" / "checkpoints/last/pretrained_model" for p in trains}
    modes = {"-": ("act", {}), **{m: ("qil", {"latent_source": m}) for m in ("recent_actions", "prior")}}
    latency = select_action_latency(
        {mode: (checkpoint[policy], overrides) for mode, (policy, overrides) in modes.items()},
        data,
        f"local/{data.name}",
        chunks=200,
    )
    rows = []
    for mode, (policy, _) in modes.items():
        runs = trains[policy]
        train = {
            "params": runs[0]["params"],
            "checkpoint_mb": runs[0]["checkpoint_mb"],
            "train_step_ms_median": statistics.median(r["train_step_ms_median"] for r in runs),
            "train_step_ms_runs": [r["train_step_ms_median"] for r in runs],
            "peak_rss_mb": statistics.median(r["peak_rss_mb"] for r in runs),
        }
        rows.append({"profile": name, "policy": policy, "mode": mode, **train, **latency[mode]})
    return rows


def markdown(rows: list[dict], info: dict) -> str:
    lines = [
        f"Machine: {info['cores']} cores, {info['memory_gb']} GB, torch threads: {info['torch_threads']}. "
        f"{info.get('task', 'StackCubes-v0')} demos. "
        "ACT and QIL trained alternately, never two at once; step time and RSS are medians over the repeats.",
        "",
        "| profile | policy | latent | params | step ms (median; each run) | peak RSS MB | ckpt MB "
        "| select_action ms p50 / p95 | per-chunk ms p50 / p95 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        each = ", ".join(f"{x:.0f}" for x in r["train_step_ms_runs"])
        lines.append(
            f"| {r['profile']} | {r['policy']} | {r['mode']} | {r['params']:,} "
            f"| {r['train_step_ms_median']:.0f} ({each}) "
            f"| {r['peak_rss_mb']:.0f} | {r['checkpoint_mb']:.1f} "
            f"| {r['select_action_ms_p50']:.2f} / {r['select_action_ms_p95']:.2f} "
            f"| {r['chunk_ms_p50']:.2f} / {r['chunk_ms_p95']:.2f} |"
        )
    keys = ("train_step_ms_median", "peak_rss_mb", "select_action_ms_p50", "chunk_ms_p50")
    lines += ["", "QIL / ACT (< 1: QIL cheaper):", "", "| profile | latent | " + " | ".join(keys) + " |"]
    lines.append("|---|---|" + "---|" * len(keys))
    act = {r["profile"]: r for r in rows if r["policy"] == "act"}
    for r in rows:
        if r["policy"] == "qil":
            ratios = " | ".join(f"{r[k] / act[r['profile']][k]:.2f}" for k in keys)
            lines.append(f"| {r['profile']} | {r['mode']} | {ratios} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profiles", nargs="*", default=["cpu", "cpu-pixels"])
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=2, help="training runs per policy, alternating")
    parser.add_argument("--report-only", action="store_true", help="rewrite the markdown from the saved json")
    parser.add_argument("--task", default="StackCubes-v0", help="whose demos the policies train on")
    parser.add_argument("--name", help="suffix of the results files (policy_cost_<name>)")
    args = parser.parse_args()
    out = HERE / "results" / ("policy_cost" + (f"_{args.name}" if args.name else ""))
    if args.report_only:
        saved = json.loads(out.with_suffix(".json").read_text())
        out.with_suffix(".md").write_text(markdown(saved["rows"], saved["machine"]))
        return
    rows = [row for name in args.profiles for row in measure_profile(name, args.steps, args.repeats, args.task)]
    info = {**machine(), "torch_threads": os.environ.get("OMP_NUM_THREADS", "default"), "task": args.task}
    out.parent.mkdir(exist_ok=True)
    out.with_suffix(".json").write_text(
        json.dumps({"machine": info, "steps": args.steps, "repeats": args.repeats, "rows": rows}, indent=1)
    )
    out.with_suffix(".md").write_text(markdown(rows, info))
    print(out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()

"""The cost of the quantizer: QIL vs LeRobot's ACT with the same dataset and sizes.

For each benchmark profile given (default: `cpu` and `cpu-pixels`), records its StackCubes-v0 demos
(cached, shared with `run_benchmark.py`), runs lerobot-train for `--steps` steps per policy, one after the
other, and reports parameters, median train step time, peak RSS, checkpoint size and `select_action`
latency (QIL in both latent modes). Writes `benchmarks/results/policy_cost.{json,md}`.

    python benchmarks/policy_cost.py --steps 60
"""

import argparse
import json
import os
from pathlib import Path

from measure import select_action_latency
from profiles import PROFILES
from run_benchmark import HERE, machine, record_demos, train_one

TASK = "StackCubes-v0"


def measure_profile(name: str, steps: int) -> list[dict]:
    profile = PROFILES[name]
    data = record_demos(profile, TASK, HERE / "runs" / name / "data" / TASK.lower().replace("-", "_"))
    rows = []
    for policy in ("act", "qil"):
        run_dir = HERE / "runs" / "policy_cost" / name / policy
        short = type(profile)(**{**profile.__dict__, "steps": steps})
        train = train_one(short, policy, 1, data, run_dir)
        checkpoint = run_dir / "checkpoints" / "last" / "pretrained_model"
        modes = {"-": {}} if policy == "act" else {m: {"latent_source": m} for m in ("recent_actions", "prior")}
        for mode, overrides in modes.items():
            latency = select_action_latency(checkpoint, data, f"local/{data.name}", overrides)
            rows.append({"profile": name, "policy": policy, "mode": mode, **train, **latency})
    return rows


def markdown(rows: list[dict], info: dict) -> str:
    lines = [
        f"Machine: {info['cores']} cores, {info['memory_gb']} GB, torch threads: {info['torch_threads']}. "
        "The policies run one after the other, never two at once.",
        "",
        "| profile | policy | latent | params | step ms (median) | peak RSS MB | ckpt MB "
        "| select_action ms p50 / p95 | per-chunk ms p50 / p95 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['profile']} | {r['policy']} | {r['mode']} | {r['params']:,} | {r['train_step_ms_median']:.1f} "
            f"| {r['peak_rss_mb']:.0f} | {r['checkpoint_mb']:.1f} "
            f"| {r['select_action_ms_p50']:.2f} / {r['select_action_ms_p95']:.2f} "
            f"| {r['chunk_ms_p50']:.2f} / {r['chunk_ms_p95']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profiles", nargs="*", default=["cpu", "cpu-pixels"])
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--report-only", action="store_true", help="rewrite the markdown from the saved json")
    args = parser.parse_args()
    out = HERE / "results"
    if args.report_only:
        saved = json.loads((out / "policy_cost.json").read_text())
        (out / "policy_cost.md").write_text(markdown(saved["rows"], saved["machine"]))
        return
    rows = [row for name in args.profiles for row in measure_profile(name, args.steps)]
    info = {**machine(), "torch_threads": os.environ.get("OMP_NUM_THREADS", "default")}
    out.mkdir(exist_ok=True)
    (out / "policy_cost.json").write_text(json.dumps({"machine": info, "steps": args.steps, "rows": rows}, indent=1))
    (out / "policy_cost.md").write_text(markdown(rows, info))
    print(Path(out / "policy_cost.md").read_text())


if __name__ == "__main__":
    main()

"""Scale checks that are too slow for the test suite; results in `benchmarks/results/scale_checks.{json,md}`.

1. Recorder memory: peak RSS of a 20-episode and of a 200-episode recording (pixels, videos encoded).
2. Training on the 200-episode video dataset: peak RSS of lerobot-train next to the size the decoded
   frames would take in memory (frames are decoded per batch, not loaded up front).
3. Parallel evaluation: lerobot-eval with `--eval.batch_size=1` and `=8` on the same seeds.

    python benchmarks/scale_checks.py --checkpoint outputs/demo/train/checkpoints/last/pretrained_model
"""

import argparse
import json
from pathlib import Path

from measure import BIN, lerobot_eval, lerobot_train, run_tracked
from run_benchmark import HERE, machine

TASK = "StackCubes-v0"
SIZE = 64


def record(episodes: int, root: Path) -> dict:
    cmd = [str(BIN / "lerobot-panda-record"), "--task", TASK, "--episodes", str(episodes)]
    cmd += ["--repo-id", f"local/{root.name}", "--root", str(root), "--obs-type", "pixels_agent_pos"]
    cmd += ["--width", str(SIZE), "--height", str(SIZE)]
    stats = run_tracked(cmd, root.parent / f"{root.name}.log")
    info = json.loads((root / "meta" / "info.json").read_text())
    disk = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    return {**stats, "episodes": info["total_episodes"], "frames": info["total_frames"], "disk_mb": disk / 2**20}


def train_on(root: Path, frames: int) -> dict:
    args = ["--policy.type=qil", "--policy.dim_model=128", "--policy.dim_feedforward=512", "--policy.chunk_size=20"]
    args += ["--policy.n_action_steps=10", "--policy.device=cpu", "--policy.push_to_hub=false"]
    args += [f"--dataset.repo_id=local/{root.name}", f"--dataset.root={root}", "--steps=30", "--batch_size=8"]
    args += ["--num_workers=0", "--save_freq=30", "--env_eval_freq=0"]
    result = lerobot_train(args, root.parent / "train_200")
    decoded_mb = frames * 2 * SIZE * SIZE * 3 / 2**20  # two uint8 cameras per frame
    return {
        "peak_rss_mb": result["peak_rss_mb"],
        "decoded_frames_mb": decoded_mb,
        "step_ms": result["train_step_ms_median"],
    }


def eval_agreement(checkpoint: Path, episodes: int) -> dict:
    out = {}
    for batch in (1, 8):
        args = [f"--policy.path={checkpoint}", "--policy.device=cpu", "--env.type=panda", f"--env.task={TASK}"]
        args += ["--env.obs_type=state", f"--eval.n_episodes={episodes}", f"--eval.batch_size={batch}", "--seed=100000"]
        info = lerobot_eval(args, HERE / "runs" / "scale" / f"eval_batch{batch}")
        metrics = info["eval_info"]["per_task"][0]["metrics"]
        out[f"batch_{batch}"] = {
            "successes": metrics["successes"],
            "max_rewards": metrics["max_rewards"],
            "wall_s": info["wall_s"],
        }
    # Max staged reward too: with a weak policy successes alone could agree by being all zero.
    out["same_per_episode"] = all(out["batch_1"][k] == out["batch_8"][k] for k in ("successes", "max_rewards"))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, help="a state-obs StackCubes QIL checkpoint for part 3")
    parser.add_argument("--eval-episodes", type=int, default=24)
    parser.add_argument("--skip-recording", action="store_true")
    args = parser.parse_args()
    work = HERE / "runs" / "scale"
    results = {"machine": machine()}
    if not args.skip_recording:
        results["record_20"] = record(20, work / "rec20")
        results["record_200"] = record(200, work / "rec200")
        results["train_on_200"] = train_on(work / "rec200", results["record_200"]["frames"])
    if args.checkpoint:
        results["eval_batch"] = eval_agreement(args.checkpoint, args.eval_episodes)
    out = HERE / "results"
    previous = json.loads((out / "scale_checks.json").read_text()) if (out / "scale_checks.json").is_file() else {}
    results = {**previous, **results}
    (out / "scale_checks.json").write_text(json.dumps(results, indent=1))
    (out / "scale_checks.md").write_text(markdown(results))
    print((out / "scale_checks.md").read_text())


def markdown(r: dict) -> str:
    lines = [f"Machine: {r['machine']['cores']} cores, {r['machine']['memory_gb']} GB.", ""]
    if "record_200" in r:
        a, b, t = r["record_20"], r["record_200"], r["train_on_200"]
        lines += [
            f"| recording ({SIZE}x{SIZE}, 2 cameras, videos) | episodes | frames | disk MB | peak RSS MB | wall s |",
            "|---|---|---|---|---|---|",
            *(
                f"| {x['episodes']} episodes | {x['episodes']} | {x['frames']} | {x['disk_mb']:.1f} "
                f"| {x['peak_rss_mb']:.0f} | {x['wall_s']:.0f} |"
                for x in (a, b)
            ),
            "",
            f"Training on the 200-episode dataset: peak RSS {t['peak_rss_mb']:.0f} MB, while its decoded frames "
            f"would take {t['decoded_frames_mb']:.0f} MB; median step {t['step_ms']:.0f} ms (batch 8).",
            "",
        ]
    if "eval_batch" in r:
        e = r["eval_batch"]
        s1, s8 = e["batch_1"]["successes"], e["batch_8"]["successes"]
        lines += [
            f"lerobot-eval, same {len(s1)} seeds: batch 1 success {100 * sum(s1) / len(s1):.0f}% "
            f"({e['batch_1']['wall_s']:.0f} s), batch 8 {100 * sum(s8) / len(s8):.0f}% "
            f"({e['batch_8']['wall_s']:.0f} s); "
            f"mean max reward {sum(e['batch_1']['max_rewards']) / len(s1):.2f} vs "
            f"{sum(e['batch_8']['max_rewards']) / len(s8):.2f}; per-episode success and max reward identical: "
            f"{e['same_per_episode']}.",
        ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()

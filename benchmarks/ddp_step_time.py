"""One process vs two data-parallel processes (LeRobot's Accelerate path, torchrun + gloo on the CPU).

Same QIL sizes as the `cpu` profile, same per-process batch; writes `benchmarks/results/ddp_step_time.{json,md}`.

    OMP_NUM_THREADS=1 python benchmarks/ddp_step_time.py --steps 40
"""

import argparse
import json
import re
import shutil
import statistics

from measure import BIN, run_tracked
from profiles import PROFILES
from run_benchmark import HERE, machine, record_demos

TASK = "StackCubes-v0"


def train(n_processes: int, steps: int, batch: int, data, out) -> dict:
    profile = PROFILES["cpu"]
    args = ["--policy.type=qil", *profile.shared_args, *profile.qil_args, "--policy.device=cpu"]
    args += ["--policy.push_to_hub=false", f"--dataset.repo_id=local/{data.name}", f"--dataset.root={data}"]
    args += [f"--steps={steps}", f"--batch_size={batch}", "--num_workers=0", f"--save_freq={steps}"]
    args += ["--env_eval_freq=0", "--log_freq=1", f"--output_dir={out}", "--wandb.enable=false"]
    launcher = [str(BIN / "lerobot-train")]
    if n_processes > 1:
        launcher = [str(BIN / "accelerate"), "launch", "--multi_gpu", "--num_processes", str(n_processes)]
        launcher += ["--num_machines", "1", "--mixed_precision", "no", "--dynamo_backend", "no"]
        launcher += [str(BIN / "lerobot-train")]
    shutil.rmtree(out, ignore_errors=True)  # lerobot-train refuses an existing output dir
    log = out.parent / f"{out.name}.log"
    stats = run_tracked([*launcher, *args], log)
    text = log.read_text()
    step_s = [float(u) + float(d) for u, d in re.findall(r"updt_s:([0-9.]+) data_s:([0-9.]+)", text)]
    median = statistics.median(step_s[len(step_s) // 2 :])  # second half: past warm-up
    return {
        "processes": n_processes,
        "per_process_batch": batch,
        "step_ms_median": 1000 * median,
        "samples_per_s": n_processes * batch / median,
        "peak_rss_mb": stats["peak_rss_mb"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--batch", type=int, default=32)
    args = parser.parse_args()
    profile = PROFILES["cpu"]
    data = record_demos(profile, TASK)
    work = HERE / "runs" / "ddp"
    rows = [train(n, args.steps, args.batch, data, work / f"p{n}") for n in (1, 2)]
    out = HERE / "results"
    (out / "ddp_step_time.json").write_text(json.dumps({"machine": machine(), "rows": rows}, indent=1))
    lines = ["| processes | batch / process | step ms (median, data + update) | samples/s | peak RSS MB (all) |"]
    lines.append("|---|---|---|---|---|")
    for r in rows:
        lines.append(
            f"| {r['processes']} | {r['per_process_batch']} | {r['step_ms_median']:.0f} "
            f"| {r['samples_per_s']:.0f} | {r['peak_rss_mb']:.0f} |"
        )
    (out / "ddp_step_time.md").write_text("\n".join(lines) + "\n")
    print((out / "ddp_step_time.md").read_text())


if __name__ == "__main__":
    main()

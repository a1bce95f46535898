"""`make demo`: record expert demos, train QIL with lerobot-train, evaluate it with lerobot-eval.

Everything goes through the real command-line tools, into `outputs/demo/`:

    data/    30 StackCubes-v0 expert demonstrations (LeRobotDataset v3), written by lerobot-panda-record
    data_moved4/  those 30 plus 4 copies of each moved to new layouts of the two cubes (lerobot-panda-move-demos)
    train/   the lerobot-train run (checkpoints, train_config.json); it evaluates in the sim at its end
    eval/    lerobot-eval on the final checkpoint: eval_info.json and episode videos
    *.log    the full output of each tool

Sized for a 2-core CPU with no GPU (15-20 minutes on this project's machine): state observations (joint
state, object poses and the red cube's offsets from the gripper and from its goal), a small transformer, and
the 30 demos' moved copies as training data (`--copies 0` trains on the 30 alone).
Rerunning resumes or skips whatever is already complete.
The full-size, image-based configuration is in the README ("Full-size configuration").
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent
TASK = "StackCubes-v0"
OBS_TYPE = "state"
# environment_state also holds the red cube's offsets from the grip site and from its stacked pose (7 -> 13
# dims): the policy then need not derive where the gripper is from the joint angles before it can aim.
# On this configuration QIL stacked 96 and 94% with them on training seeds 2 and 3, 88 and 90% without
# (benchmarks/README, "Object offsets in the observation"); 92% on seed 1, ACT 94% over the three seeds.
ENV_ARGS = [f"--env.task={TASK}", f"--env.obs_type={OBS_TYPE}", "--env.object_offsets=true"]
POLICY_ARGS = [
    "--policy.type=qil",
    "--policy.quantizer=vq",
    "--policy.codebook_size=32",
    "--policy.latent_source=recent_actions",  # the paper's Algorithm 1 (the default, "prior", is one flag away)
    "--policy.dim_model=128",
    "--policy.n_heads=4",
    "--policy.dim_feedforward=512",
    "--policy.n_encoder_layers=2",
    "--policy.n_vae_encoder_layers=2",
    "--policy.chunk_size=20",
    # ACT's temporal ensembling: a new chunk every control step, overlapping chunks averaged. It does not
    # change training; set here, the evaluation during training and lerobot-eval both deploy it (on this
    # configuration it lifted the final success from 60% with 10 open-loop actions per chunk to 72%).
    "--policy.n_action_steps=1",
    "--policy.temporal_ensemble_coeff=0.01",
    "--policy.optimizer_lr=3e-4",
    # No dropout (ACT's default is 0.1): on this configuration 0 stacked 88 and 90% on training seeds 2 and 3
    # against 56 and 86% at 0.1 (0.3: 12%); benchmarks/README, "Regularisation".
    "--policy.dropout=0",
    "--policy.device=cpu",
    "--policy.push_to_hub=false",
]


def run(cmd: list[str], log: Path) -> None:
    """Run one tool, its output to `log`; on failure show the tail of the log and stop."""
    print(f"$ {' '.join(cmd)}\n  (log: {log})", flush=True)
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
    # On 2 cores, one torch thread plus one data-loading worker is the fastest split (measured 142 ms
    # per step vs 190 ms with 2 threads and loading in the main process).
    env.setdefault("OMP_NUM_THREADS", "1")
    with log.open("a") as out:
        code = subprocess.call(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)
    if code != 0:
        sys.exit(f"{Path(cmd[0]).name} failed with exit code {code}; last lines of {log}:\n{log.read_text()[-3000:]}")


def train(out: Path, data: Path, steps: int) -> Path:
    last = out / "train" / "checkpoints" / "last"
    log = out / "train.log"
    if (last / "training_state" / "training_step.json").is_file():
        step = json.loads((last / "training_state" / "training_step.json").read_text())["step"]
        if step >= steps:
            print(f"training already finished ({step} steps)")
            return last / "pretrained_model"
        run(
            [str(BIN / "lerobot-train"), "--resume=true", f"--config_path={last}/pretrained_model/train_config.json"],
            log,
        )
        return last / "pretrained_model"
    if (out / "train").exists():  # a run that died before its first checkpoint: nothing to keep
        shutil.rmtree(out / "train")
    run(
        [
            str(BIN / "lerobot-train"),
            *POLICY_ARGS,
            f"--dataset.repo_id=local/panda_{TASK.lower()}",
            f"--dataset.root={data}",
            "--env.type=panda",
            *ENV_ARGS,
            f"--env_eval_freq={steps}",
            "--eval.n_episodes=10",
            "--eval.batch_size=1",
            f"--steps={steps}",
            "--batch_size=64",
            "--num_workers=1",
            f"--save_freq={max(steps // 4, 1)}",
            "--log_freq=100",
            f"--output_dir={out / 'train'}",
            "--wandb.enable=false",
        ],
        log,
    )
    return last / "pretrained_model"


def move_demos(demos: Path, copies: int, out: Path) -> Path:
    """The demos and `copies` moved copies of each at `out`, written unless they are there already (the tool
    writes through `out.partial`, so `out` is whole); copies of another recording are refused."""
    expected = json.loads((demos / "meta" / "info.json").read_text())["total_episodes"] * (copies + 1)
    if out.exists():
        total = json.loads((out / "meta" / "info.json").read_text())["total_episodes"]
        if total != expected:
            sys.exit(f"{out} holds {total} episodes, not {expected}: remove it to move the demos again")
        print(f"moved copies already written ({total} episodes)")
        return out
    move = [str(BIN / "lerobot-panda-move-demos"), "--demos", str(demos), "--out", str(out), "--copies", str(copies)]
    run(move, out.parent / "move.log")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"))
    parser.add_argument("--episodes", type=int, default=30, help="expert demonstrations to record")
    parser.add_argument("--steps", type=int, default=3000, help="training steps")
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument(
        "--copies", type=int, default=4, help="moved copies of each demo to train on beside it (0: the demos alone)"
    )
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    data = args.out / "data"
    record = [str(BIN / "lerobot-panda-record"), "--task", TASK, "--episodes", str(args.episodes)]
    record += ["--repo-id", f"local/panda_{TASK.lower()}", "--root", str(data), "--obs-type", OBS_TYPE, "--seed", "0"]
    record += ["--object-offsets"]
    run(record, args.out / "record.log")
    if args.copies:
        data = move_demos(data, args.copies, args.out / f"data_moved{args.copies}")

    checkpoint = train(args.out, data, args.steps)

    eval_dir = args.out / "eval"
    evaluate = [str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", "--policy.device=cpu"]
    evaluate += ["--env.type=panda", *ENV_ARGS]
    evaluate += [f"--eval.n_episodes={args.eval_episodes}", "--eval.batch_size=2", "--seed=100000"]
    run([*evaluate, f"--output_dir={eval_dir}"], args.out / "eval.log")

    overall = json.loads((eval_dir / "eval_info.json").read_text())["overall"]
    minutes = (time.perf_counter() - start) / 60
    print(
        f"\nQIL on {TASK}: success {overall['pc_success']:.1f}% over {overall['n_episodes']} episodes "
        f"(seeds 100000+, unseen in the demos), avg max reward {overall['avg_max_reward']:.2f} "
        f"of 2 subtasks, {minutes:.1f} min in all.\n"
        f"  training data: {data}\n  checkpoint: {checkpoint}\n"
        f"  eval videos: {eval_dir / 'videos'}\n  logs: {args.out}/*.log"
    )


if __name__ == "__main__":
    main()

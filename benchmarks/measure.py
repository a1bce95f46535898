"""Measurement helpers shared by the benchmarks: real lerobot-train / lerobot-eval processes, their peak
memory, per-step training time from LeRobot's own log, and `select_action` latency of a checkpoint."""

import argparse
import itertools
import json
import os
import re
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil

BIN = Path(sys.executable).parent
ENV = {
    **os.environ,
    "HF_HUB_OFFLINE": "1",
    "MUJOCO_GL": "egl",
    "WANDB_MODE": "disabled",
    "TOKENIZERS_PARALLELISM": "false",
}
# One torch thread: with a data-loading worker beside it this is the fastest split of 2 cores (142 ms per
# step vs 190 ms with 2 threads), and two processes never fight over threads (which slows torch by 2-5x).
ENV.setdefault("OMP_NUM_THREADS", "1")
PSS_EVERY = 10  # run_tracked reads PSS every 10th sample (2 s)
CLOSED = 0.5  # a panda gripper command (0 closed, 1 open) below this closes the fingers


def record_expert_demos(
    root: Path,
    task: str,
    episodes: int,
    seed: int,
    obs_type: str,
    image_size: tuple[int, int] | None = None,
    object_offsets: bool = False,
    action_type: str = "joint_pos",
    sort_distractors: bool = False,
    perturb_waypoints: bool = False,
    seed_list: tuple[int, ...] = (),
    fine_offsets: bool = False,
    pauses: bool = True,
    grasp_misses: bool = False,
) -> Path:
    """Record (or resume to) `episodes` expert demos of `task` from `seed` (or from the seeds `seed_list`) into
    `root` with `lerobot-panda-record`; returns `root`."""
    seeds = ["--seed-list", ",".join(map(str, seed_list))] if seed_list else ["--seed", str(seed)]
    cmd = [str(BIN / "lerobot-panda-record"), "--task", task, "--episodes", str(episodes), *seeds]
    cmd += ["--repo-id", f"local/{root.name}", "--root", str(root), "--obs-type", obs_type]
    if image_size:
        cmd += ["--height", str(image_size[0]), "--width", str(image_size[1])]
    if object_offsets:
        cmd.append("--object-offsets")
    if fine_offsets:
        cmd.append("--fine-offsets")
    if sort_distractors:
        cmd.append("--sort-distractors")
    if perturb_waypoints:
        cmd.append("--perturb-waypoints")
    if not pauses:
        cmd.append("--no-pauses")
    if grasp_misses:
        cmd.append("--grasp-misses")
    cmd += ["--action-type", action_type]
    subprocess.run(cmd, check=True, env=ENV, stdout=subprocess.DEVNULL)
    return root


def run_tracked(cmd: list[str], log_path: Path, cwd: Path | None = None, append: bool = False) -> dict:
    """Run `cmd`, tee its output to `log_path` (after what it holds if `append`), and sample the memory of
    its process tree: RSS every 0.2 s (the tree's sum, which counts pages the processes share once per
    process, and the first process's own), PSS every `PSS_EVERY` samples (shared pages split between the
    processes that map them, so the sum counts each once; reading it walks every mapping, hence less often)."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    peak = {"rss": 0, "main_rss": 0, "pss": 0}
    start = time.perf_counter()
    with open(log_path, "a" if append else "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=ENV, cwd=cwd)
        ps = psutil.Process(proc.pid)
        stop = threading.Event()

        def sample():
            for i in itertools.count():
                if stop.is_set():
                    return
                try:
                    tree = [ps, *ps.children(recursive=True)]
                    rss = [p.memory_info().rss for p in tree]
                    peak["rss"], peak["main_rss"] = max(peak["rss"], sum(rss)), max(peak["main_rss"], rss[0])
                    if i % PSS_EVERY == 0:
                        peak["pss"] = max(peak["pss"], sum(p.memory_full_info().pss for p in tree))
                except psutil.Error:
                    pass
                stop.wait(0.2)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        returncode = proc.wait()
        stop.set()
        sampler.join()
    if returncode != 0:
        tail = log_path.read_text()[-3000:]
        raise RuntimeError(f"{Path(cmd[0]).name} exited with {returncode}; log {log_path}:\n{tail}")
    mb = {f"peak_{k}_mb": v / 2**20 for k, v in peak.items()}
    return {"wall_s": time.perf_counter() - start, **mb}


def last_checkpoint(out_dir: Path) -> Path | None:
    """The `pretrained_model` of a lerobot-train output dir's last checkpoint, if it has one."""
    last = out_dir / "checkpoints" / "last" / "pretrained_model"
    return last if last.is_dir() else None


def train_log(out_dir: Path) -> Path:
    """Where `lerobot_train` keeps the full output of the run in `out_dir`: beside it, `<name>.train.log`."""
    return out_dir.parent / f"{out_dir.name}.train.log"


def lerobot_train(args: list[str], out_dir: Path, resume: bool = False) -> dict:
    """Run lerobot-train with `--log_freq=1` and return params, median step time and peak RSS.

    With `resume` and a checkpoint in `out_dir` (a run stopped part way, or a copy of a shorter run), LeRobot's
    own resume continues from the last one with its saved config (of `args` only `--steps` and `--save_freq`
    apply then, so a copy trains on to more steps) into `out_dir`, and the log grows, so the step-time
    median covers every step run (one repeated after the last checkpoint counts twice); wall time and peak
    RSS are those of the resumed part (`resumed` says so)."""
    log_path = train_log(out_dir)
    last = last_checkpoint(out_dir) if resume else None
    if resumed := last is not None:
        cmd = [str(BIN / "lerobot-train"), f"--config_path={last / 'train_config.json'}", "--resume=true"]
        cmd += [a for a in args if a.startswith(("--steps=", "--save_freq="))] + [f"--output_dir={out_dir}"]
    else:
        cmd = [str(BIN / "lerobot-train"), *args, f"--output_dir={out_dir}", "--log_freq=1", "--wandb.enable=false"]
    stats = run_tracked(cmd, log_path, append=resumed)
    log = log_path.read_text()
    update_s = [float(x) for x in re.findall(r"updt_s:([0-9.]+)", log)]
    data_s = [float(x) for x in re.findall(r"data_s:([0-9.]+)", log)]
    warm = slice(min(5, len(update_s) // 2), None)  # the first steps pay for allocation and caches
    return {
        **stats,
        "params": int(re.search(r"num_learnable_params=(\d+)", log).group(1)),
        "train_step_ms_median": 1000 * statistics.median(update_s[warm]),
        "data_ms_median": 1000 * statistics.median(data_s[warm]),
        "checkpoint_mb": (out_dir / "checkpoints/last/pretrained_model/model.safetensors").stat().st_size / 2**20,
        "final_losses": _last_metrics(log),
        "resumed": resumed,
    }


def _last_metrics(log: str) -> dict:
    """The metrics of the last training log line (loss, grad norm and the policy's loss dict)."""
    lines = [line for line in log.splitlines() if " loss:" in line and "step:" in line]
    if not lines:
        return {}
    metrics = lines[-1].split(" loss:", 1)[1]
    return {k: float(v) for k, v in re.findall(r"(\w+):(-?[0-9.]+(?:e[-+]?\d+)?)", "loss:" + metrics)}


def lerobot_eval(args: list[str], out_dir: Path) -> dict:
    """Run lerobot-eval and return its eval_info.json (plus peak RSS and wall time)."""
    stats = run_tracked(
        [str(BIN / "lerobot-eval"), *args, f"--output_dir={out_dir}"], out_dir.parent / f"{out_dir.name}.eval.log"
    )
    return {**stats, "eval_info": json.loads((out_dir / "eval_info.json").read_text())}


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def load_checkpoint(checkpoint: Path | str, overrides: dict | None = None, **make_policy_kwargs):
    """(policy, preprocessor, postprocessor) of a checkpoint through LeRobot's factories, with config
    overrides (e.g. `latent_source`); `make_policy_kwargs` is `ds_meta=` or `env_cfg=`."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import make_policy, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    cfg = PreTrainedConfig.from_pretrained(checkpoint)
    cfg.pretrained_path = str(checkpoint)
    for key, value in (overrides or {}).items():
        setattr(cfg, key, value)
    policy = make_policy(cfg, **make_policy_kwargs)
    pre, post = make_pre_post_processors(cfg, pretrained_path=str(checkpoint))
    return policy, pre, post


def sample_frames(ds, n: int) -> list[dict]:
    """`n` frames of a LeRobotDataset drawn without replacement (seed 0), for the open-loop probes."""
    import numpy as np

    picks = np.random.default_rng(0).choice(len(ds), size=min(n, len(ds)), replace=False)
    return [ds[int(i)] for i in picks]


def labelled(item: str) -> tuple[str, str]:
    """An argparse `type` for LABEL=PATH items (several checkpoints or datasets, each named in the results)."""
    label, sep, path = item.partition("=")
    if not (sep and label and path):
        raise argparse.ArgumentTypeError(f"takes LABEL=PATH, got {item!r}")
    return label, path


def checkpoint_config(checkpoint: Path | str) -> dict:
    """The policy config a checkpoint was saved with (its `config.json`), e.g. `type`, `chunk_size`."""
    config = Path(checkpoint) / "config.json"
    if not config.is_file():
        raise SystemExit(f"error: {checkpoint} is not a pretrained_model directory (no config.json)")
    return json.loads(config.read_text())


# the panda env's `object_offsets` / `fine_offsets` combinations an environment_state can be recorded with
OFFSET_OPTIONS = tuple(
    {"object_offsets": o, "fine_offsets": f} for o, f in ((False, False), (True, False), (True, True))
)


def checkpoint_offsets(checkpoint: Path | str, task: str) -> dict[str, bool]:
    """The panda env's `object_offsets` and `fine_offsets` that `checkpoint` was trained on (its
    environment_state input has their length)."""
    from lerobot_env_panda.tasks import TASKS

    dim = checkpoint_config(checkpoint)["input_features"]["observation.environment_state"]["shape"][0]
    return next(opts for opts in OFFSET_OPTIONS if len(TASKS[task].state_names(**opts)) == dim)


def checkpoint_action_type(checkpoint: Path | str) -> str:
    """The panda env's `action_type` a checkpoint was trained on, from its action's length."""
    from lerobot_env_panda.panda_env import ACTION_DIMS

    dim = checkpoint_config(checkpoint)["output_features"]["action"]["shape"][0]
    return next(name for name, d in ACTION_DIMS.items() if d == dim)


def open_loop_predictor(checkpoint: Path | str, ds, frames: list[dict]):
    """(observations, predict): the frames' observations stacked into a raw batch, and a function from such a
    batch to the checkpoint's unnormalized (N, chunk, A) chunks through LeRobot's processors. QIL predicts
    with its `prior` latent (it needs no action history, so a probe sees one observation's effect alone)."""
    import torch

    is_qil = checkpoint_config(checkpoint)["type"] == "qil"
    overrides = {"device": "cpu", **({"latent_source": "prior"} if is_qil else {})}
    policy, pre, post = load_checkpoint(checkpoint, overrides, ds_meta=ds.meta)
    policy.eval()
    keys = [k for k in frames[0] if k.startswith("observation.")]
    observations = {k: torch.stack([f[k] for f in frames]) for k in keys}
    tasks = [f["task"] for f in frames]

    def predict(batch: dict) -> "torch.Tensor":
        with torch.inference_mode():
            return post(policy.predict_action_chunk(pre({**batch, "task": tasks})))

    return observations, predict


def select_action_latency(
    runs: dict[str, tuple[Path, dict]], dataset_root: Path, repo_id: str, chunks: int = 50
) -> dict:
    """Time `policy.select_action` on normalized dataset observations (policy only, processors excluded).

    runs: name -> (checkpoint, config overrides). The policies take turns, one chunk's worth of control
    steps each, so a drift in the machine's speed (this 2-core machine varies by 30% within minutes) hits
    them alike. Returns, per name, p50/p95 per control step (every call) and per chunk (the calls that
    ran the network).
    """
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata(repo_id, root=dataset_root)
    frame = LeRobotDataset(repo_id, root=dataset_root)[0]
    loaded = {}
    for name, (checkpoint, overrides) in runs.items():
        policy, pre, _ = load_checkpoint(checkpoint, overrides, ds_meta=meta)
        policy.reset()
        loaded[name] = (policy, pre({k: v for k, v in frame.items() if k.startswith("observation")}))
    per_step = {name: [] for name in runs}
    per_chunk = {name: [] for name in runs}
    with torch.inference_mode():
        for turn in range(chunks + 1):  # the first turn is a warm-up
            for name, (policy, obs) in loaded.items():
                for _ in range(policy.config.n_action_steps):
                    runs_network = policy.config.temporal_ensemble_coeff is not None or not policy._action_queue
                    start = time.perf_counter()
                    policy.select_action(obs)
                    elapsed = 1000 * (time.perf_counter() - start)
                    if turn:
                        per_step[name].append(elapsed)
                        if runs_network:
                            per_chunk[name].append(elapsed)
    return {
        name: {
            "select_action_ms_p50": percentile(per_step[name], 0.5),
            "select_action_ms_p95": percentile(per_step[name], 0.95),
            "chunk_ms_p50": percentile(per_chunk[name], 0.5),
            "chunk_ms_p95": percentile(per_chunk[name], 0.95),
            "n_chunks": len(per_chunk[name]),
        }
        for name in runs
    }

"""Measure the Panda suite: expert success, episode length, sim speed, render cost, recording time.

    nice -n 10 .venv/bin/python benchmarks/env_report.py            # full report (~20 min on 2 cores)
    .venv/bin/python benchmarks/env_report.py --seeds 20 --record-episodes 2   # quick look

Writes ``benchmarks/results/env_report.json`` and ``env_report.md`` and one contact sheet per
task to ``envs/docs/<task>.png``. Expert success uses seeds ``0 .. seeds-1`` with
``obs_type="state"``; recording uses the real ``lerobot-panda-record`` code path (default
``pixels_agent_pos``, videos encoded) into a temporary directory.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from lerobot_env_panda.experts import make_expert  # noqa: E402
from lerobot_env_panda.panda_env import CONTROL_HZ, HOME_QPOS, PandaEnv  # noqa: E402
from lerobot_env_panda.tasks import TASKS  # noqa: E402
from lerobot_env_panda.visualize import write_contact_sheet  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results"
DOCS = REPO / "envs" / "docs"
DOC_NAMES = {"BoxLid-v0": "box_lid", "StackCubes-v0": "stack_cubes", "RingInsertion-v0": "ring_insertion"}


def run_expert(env: PandaEnv, seed: int, max_steps: int) -> tuple[int, bool]:
    """One expert episode: (control steps taken, success)."""
    obs, info = env.reset(seed=seed)
    expert = make_expert(env)
    steps = 0
    while steps < max_steps:
        obs, _, terminated, _, info = env.step(expert(obs))
        steps += 1
        if terminated:
            break
    return steps, bool(info["is_success"])


def expert_success(task: str, seeds: int, max_steps: int = 300) -> dict:
    """Roll the expert out on seeds 0..seeds-1; success rate, failures, lengths, throughput."""
    env = PandaEnv(task, obs_type="state")
    lengths, failures, steps = [], [], 0
    started = time.perf_counter()
    for seed in range(seeds):
        length, success = run_expert(env, seed, max_steps)
        steps += length
        if success:
            lengths.append(length)
        else:
            failures.append(seed)
    elapsed = time.perf_counter() - started
    return {
        "seeds": f"0..{seeds - 1}",
        "successes": len(lengths),
        "episodes": seeds,
        "success_rate": len(lengths) / seeds,
        "failed_seeds": failures,
        "episode_length_mean": round(statistics.mean(lengths), 1) if lengths else None,
        "episode_length_median": statistics.median(lengths) if lengths else None,
        "episode_length_min": min(lengths, default=None),
        "episode_length_max": max(lengths, default=None),
        "expert_steps_per_s": round(steps / elapsed, 1),
    }


def sim_speed(task: str, steps: int = 1000) -> float:
    """Control steps per second with ``obs_type="state"`` (physics + observation, no IK, no render)."""
    env = PandaEnv(task, obs_type="state")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = [np.append(HOME_QPOS + rng.normal(0, 0.1, 7), rng.uniform()) for _ in range(steps)]
    started = time.perf_counter()
    for i, action in enumerate(actions):
        env.step(action)
        if i % 200 == 199:
            env.reset(seed=i)
    return round(steps / (time.perf_counter() - started), 1)


def render_cost(task: str, frames: int = 60) -> dict[str, float]:
    """Milliseconds per rendered frame for each camera at the default image size."""
    env = PandaEnv(task, obs_type="pixels_agent_pos")
    env.reset(seed=0)
    renderer = env._renderer
    result = {}
    for cam in env.cameras:
        renderer.update_scene(env.data, camera=cam)
        renderer.render()
        started = time.perf_counter()
        for _ in range(frames):
            mujoco.mj_step(env.model, env.data)
            renderer.update_scene(env.data, camera=cam)
            renderer.render()
        result[cam] = round(1000 * (time.perf_counter() - started) / frames, 2)
    result["size"] = f"{env.observation_width}x{env.observation_height}"
    env.close()
    return result


def recording_time(task: str, episodes: int, workdir: Path) -> dict:
    """Wall time of ``lerobot-panda-record`` for ``episodes`` pixel episodes with videos."""
    from lerobot_env_panda.record import parse_args, record

    root = workdir / DOC_NAMES[task]
    args = parse_args(["--task", task, "--episodes", str(episodes), "--repo-id", f"local/{DOC_NAMES[task]}",
                       "--root", str(root)])  # fmt: skip
    started = time.perf_counter()
    report = record(args)
    elapsed = time.perf_counter() - started
    size_mb = sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 1e6
    return {"episodes": report["episodes"], "discarded": report["discarded_now"], "seconds": round(elapsed, 1),
            "dataset_mb": round(size_mb, 2), "obs_type": args.obs_type}  # fmt: skip


def to_markdown(report: dict) -> str:
    lines = [
        "# Panda suite report",
        "",
        f"Machine: {report['machine']}; mujoco {report['mujoco']}; control rate {CONTROL_HZ} Hz; "
        f"images {report['image_size']} (shadows/reflections off, MUJOCO_GL={report['mujoco_gl']}).",
        "",
        "| task | expert success | seeds | episode length mean / median (min-max) | state steps/s | "
        "expert steps/s (with IK) | ms/frame top | ms/frame front | record 30 ep (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for task, r in report["tasks"].items():
        e, rec = r["expert"], r.get("recording") or {}
        lines.append(
            f"| {task} | {e['successes']}/{e['episodes']} ({100 * e['success_rate']:.1f}%) | {e['seeds']} | "
            f"{e['episode_length_mean']} / {e['episode_length_median']} ({e['episode_length_min']}-"
            f"{e['episode_length_max']}) | {r['state_steps_per_s']} | {e['expert_steps_per_s']} | "
            f"{r['render_ms']['top']} | {r['render_ms']['front']} | "
            f"{rec.get('seconds', 'n/a')} ({rec.get('episodes', '-')} ep, {rec.get('discarded', '-')} discarded) |"
        )
    failed = {t: r["expert"]["failed_seeds"] for t, r in report["tasks"].items() if r["expert"]["failed_seeds"]}
    lines += ["", f"Failed seeds: {failed or 'none'}.", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--record-episodes", type=int, default=30, help="0 skips the recording measurement")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS))
    args = parser.parse_args()
    report = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "mujoco": mujoco.__version__,
        "mujoco_gl": os.environ["MUJOCO_GL"],
        "image_size": "128x128",
        "tasks": {},
    }
    workdir = Path(tempfile.mkdtemp(prefix="panda_report_"))
    try:
        for task in args.tasks:
            print(f"== {task}", flush=True)
            entry = {"expert": expert_success(task, args.seeds)}
            print(entry["expert"], flush=True)
            entry["state_steps_per_s"] = sim_speed(task)
            entry["render_ms"] = render_cost(task)
            print(entry["state_steps_per_s"], entry["render_ms"], flush=True)
            if args.record_episodes:
                entry["recording"] = recording_time(task, args.record_episodes, workdir)
                print(entry["recording"], flush=True)
            entry["picture"] = str((DOCS / f"{DOC_NAMES[task]}.png").relative_to(REPO))
            write_contact_sheet(task, DOCS / f"{DOC_NAMES[task]}.png", seed=0, size=160, rows=5)
            report["tasks"][task] = entry
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "env_report.json").write_text(json.dumps(report, indent=2))
    (RESULTS / "env_report.md").write_text(to_markdown(report))
    print(to_markdown(report))


if __name__ == "__main__":
    main()

"""QIL vs LeRobot's ACT on the Panda suite: `make bench [PROFILE=cpu|cpu-pixels|gpu]`.

For each task of the profile: record the demos once, then for each policy and training seed train with
lerobot-train, evaluate with lerobot-eval on seeds never used for the demos (QIL in both latent modes,
from the same checkpoint) and time `select_action`; once both policies of a task and seed are trained,
the two are timed again taking turns in one process, and the report's QIL / ACT latency ratios use that.
Each training, each evaluation and each (profile, task, policy, seed) result is cached under
`benchmarks/runs/<profile>/<task>/<policy>_seed<seed>/`, so an interrupted run resumes from the first step
not done. The tables and the figure are written to `benchmarks/results/<profile>.{json,md,png}`;
`--report-only` writes them from the finished runs alone.
"""

import argparse
import json
import platform
import shutil
import subprocess
import sys
from dataclasses import replace
from functools import partial
from pathlib import Path

import psutil
from measure import (
    ENV,
    last_checkpoint,
    lerobot_eval,
    lerobot_train,
    record_expert_demos,
    select_action_latency,
    train_log,
)
from profiles import PROFILES, Profile
from report import write_report

HERE = Path(__file__).resolve().parent
POLICIES = ("act", "qil")
QIL_MODES = ("prior", "recent_actions")  # both evaluated from every QIL checkpoint


def data_root(profile: Profile, task: str) -> Path:
    """Where the profile's demos of `task` live (its other datasets sit beside them): those of the profile it
    continues, if it names one, whose runs' saved configs point there."""
    return HERE / "runs" / (profile.continues or profile.name) / "data" / task.lower().replace("-", "_")


def record_demos(profile: Profile, task: str) -> Path:
    """The profile's demos of `task` (recorded once): the dataset root."""
    root = data_root(profile, task)
    return record_expert_demos(
        root,
        task,
        profile.n_demos,
        profile.demo_seed,
        profile.obs_type,
        profile.image_size,
        profile.object_offsets,
        profile.action_type,
        profile.sort_distractors,
        profile.perturb_waypoints,
        profile.demo_seeds,
        profile.fine_offsets,
        profile.expert_pauses,
        grasp_misses=profile.grasp_misses,
    )


def made_beside(demos: Path, suffix: str, make) -> Path:
    """The dataset `make(demos, out)` writes at `out`, `demos`' sibling named with `suffix`; made once."""
    out = demos.with_name(demos.name + suffix)
    if not out.exists():
        stats = make(demos, out)
        if stats:
            print(f"{out.name}: {stats}")
    return out


def training_data(profile: Profile, task: str) -> Path:
    """The dataset root a profile trains `task` on: its demos, plus recovery episodes if it asks for them
    (on top of the source profile's own training data where `source.chains_data`, so recovery profiles
    chain DAgger iterations), or copies of the demos with the distractors redrawn, of their placing
    segments, or moved to new layouts; and another profile's training data from the pinch or the lift on
    beside them, then the expert's retry segments from the peg's top."""
    if profile.retry_segments:
        from retry_segments import OFFSET_MM, write_retry_segments

        n, mm = profile.retry_segments, profile.retry_unstick_mm
        base = training_data(replace(profile, retry_segments=0, retry_unstick_mm=0.0), task)
        seeds = list(profile.demo_layouts)
        make = partial(write_retry_segments, seeds=seeds, retries=n, offset_mm=OFFSET_MM, unstick_mm=mm)
        return made_beside(base, f"_retry{n}" + (f"_unstick{mm:g}" if mm else ""), make)
    if profile.pinch_segments_from:
        from pinch_segments import write_pinch_segments

        source, start = profile.pinch_segments_from
        base = training_data(replace(profile, pinch_segments_from=None), task)
        other = training_data(PROFILES[source], task)
        return made_beside(base, f"_{start}", partial(write_pinch_segments, other=other, start=start))
    if profile.placing_copies:
        from placing_copies import write_placing_copies

        n = profile.placing_copies
        return made_beside(record_demos(profile, task), f"_placing{n}", partial(write_placing_copies, task, copies=n))
    if profile.distractor_copies:
        from distractor_copies import write_copies

        make = partial(write_copies, copies=profile.distractor_copies, rows=profile.redrawn_rows)
        return made_beside(record_demos(profile, task), f"_copies{profile.distractor_copies}", make)
    if profile.warp_copies:
        from lerobot_env_panda.moved_demos import write_moved_copies

        make = partial(write_moved_copies, copies=profile.warp_copies, verify=profile.verify_copies)
        suffix = f"_warp{profile.warp_copies}{'v' if profile.verify_copies else ''}"
        return made_beside(record_demos(profile, task), suffix, make)
    if profile.recovery_from is None:
        return record_demos(profile, task)
    source, step = PROFILES[profile.recovery_from[0]], profile.recovery_from[1]
    base = training_data(source, task) if source.chains_data else record_demos(profile, task)
    if profile.demo_repeats > 1:
        from demo_copies import repeat_demos

        base = made_beside(base, f"_x{profile.demo_repeats}", partial(repeat_demos, times=profile.demo_repeats))
    demos = data_root(profile, task)
    out = demos.with_name(demos.name + "_recovery")
    if not out.exists():
        checkpoint = run_path(source, task, "qil", 1) / "train" / "checkpoints" / f"{step:06d}" / "pretrained_model"
        if not checkpoint.is_dir():
            sys.exit(f"profile {profile.name!r} needs {checkpoint}: run `--profile {source.name}` first")
        drive = {**source.eval_overrides, "latent_source": "prior"}
        cmd = [sys.executable, str(HERE / "recovery_demos.py"), "--checkpoint", str(checkpoint.relative_to(HERE))]
        cmd += ["--demos", str(base), "--out", str(out), "--demo-seeds", str(profile.n_demos), "--name", profile.name]
        cmd += [*profile.recovery_args, *(f"--set={k}={json.dumps(v)}" for k, v in drive.items())]
        subprocess.run(cmd, check=True, env=ENV, cwd=HERE)
    return out


def env_args(profile: Profile, task: str) -> list[str]:
    args = ["--env.type=panda", f"--env.task={task}", f"--env.obs_type={profile.obs_type}"]
    if profile.image_size:
        args += [
            f"--env.observation_height={profile.image_size[0]}",
            f"--env.observation_width={profile.image_size[1]}",
        ]
    if profile.object_offsets:
        args.append("--env.object_offsets=true")
    if profile.fine_offsets:
        args.append("--env.fine_offsets=true")
    if profile.action_type != "joint_pos":
        args.append(f"--env.action_type={profile.action_type}")
    if profile.sort_distractors:
        args.append("--env.sort_distractors=true")
    return args


def train_one(profile: Profile, policy: str, seed: int, data: Path, out_dir: Path, resume: bool = False) -> dict:
    """Train with lerobot-train into `out_dir`; checkpoints every `profile.save_freq` steps (0: only the last).
    A run already in `out_dir` is continued from its last checkpoint if `resume`, else started again."""
    args = [f"--policy.type={policy}", *profile.shared_args, f"--policy.device={profile.device}"]
    args += [*(profile.qil_args if policy == "qil" else ()), "--policy.push_to_hub=false"]
    args += [f"--dataset.repo_id=local/{data.name}", f"--dataset.root={data}", f"--steps={profile.steps}"]
    args += [f"--batch_size={profile.batch_size}", "--num_workers=1"]
    args += [f"--save_freq={profile.save_freq or profile.steps}", "--env_eval_freq=0", f"--seed={seed}"]
    resume = resume and last_checkpoint(out_dir) is not None
    if out_dir.exists() and not resume:
        shutil.rmtree(out_dir)
    print(f"[lerobot-train] {policy} seed {seed}, {profile.steps} steps -> {out_dir.relative_to(HERE)}", flush=True)
    return lerobot_train(args, out_dir, resume=resume)


def cached(path: Path, make) -> dict:
    """`make()`'s result, computed once and kept in `path`, so an interrupted benchmark resumes from it."""
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(make(), indent=1))
    return json.loads(path.read_text())


def run_path(profile: Profile, task: str, policy: str, seed: int) -> Path:
    return HERE / "runs" / profile.name / task / f"{policy}_seed{seed}"


def finished(profile: Profile, task: str, policy: str, seed: int) -> dict | None:
    """The cached result of a run that has been trained, evaluated and timed; None if it has not."""
    path = run_path(profile, task, policy, seed) / "result.json"
    return json.loads(path.read_text()) if path.is_file() else None


def train(profile: Profile, task: str, policy: str, seed: int, data: Path) -> dict:
    """Train one (task, policy, seed) into `run_path(...)/train`; its stats are cached apart from the
    evaluations, so an interrupted evaluation keeps the training, and an interrupted training continues
    from its last checkpoint (`Profile.save_freq`)."""
    out = run_path(profile, task, policy, seed) / "train"
    if profile.continues and not out.exists():
        copy_continued_run(profile, task, policy, seed, out)
    return cached(out.with_suffix(".json"), partial(train_one, profile, policy, seed, data, out, resume=True))


def copy_continued_run(profile: Profile, task: str, policy: str, seed: int, out: Path) -> None:
    """Copy the training run `profile` continues (`Profile.continues`, checked) into `out`, with its log, so
    that resuming it there trains on to `profile.steps`; the source run is left as it was."""
    source = PROFILES[profile.continues]
    if not differs_only_in(profile, source, "name", "train_seeds", "steps", "continues") or source.continues:
        sys.exit(f"profile {source.name!r} differs from {profile.name!r} in more than steps and seeds: not continued")
    if source.steps >= profile.steps:
        sys.exit(f"profile {profile.name!r} must train more than {source.name!r}'s {source.steps} steps to continue it")
    source_out = run_path(source, task, policy, seed) / "train"
    if not source_out.with_suffix(".json").is_file():
        sys.exit(
            f"profile {profile.name!r} continues {source.name!r}'s {policy} seed {seed}, which is not trained: "
            f"run_benchmark.py --profile {source.name} --policies {policy} --seeds {seed}"
        )
    partial_copy = out.with_name(out.name + ".partial")  # renamed when whole: an interrupted copy is redone
    shutil.rmtree(partial_copy, ignore_errors=True)
    shutil.copytree(source_out, partial_copy, symlinks=True)  # `checkpoints/last` stays a link to the copy's last
    shutil.copy2(train_log(source_out), train_log(out))
    partial_copy.rename(out)


def evaluate(profile: Profile, task: str, checkpoint: Path, out: Path, overrides: dict) -> dict:
    args = [f"--policy.path={checkpoint}", f"--policy.device={profile.device}", *env_args(profile, task)]
    args += [f"--policy.{k}={v}" for k, v in {**profile.eval_overrides, **overrides}.items()]
    args += [f"--eval.n_episodes={profile.eval_episodes}", "--eval.batch_size=2", f"--seed={profile.eval_seed}"]
    print(f"[lerobot-eval] {out.relative_to(HERE)}", flush=True)
    result = lerobot_eval(args, out)
    metrics = [t["metrics"] for t in result["eval_info"]["per_task"]]
    return {
        "success": [bool(s) for m in metrics for s in m["successes"]],
        "max_reward": [float(r) for m in metrics for r in m["max_rewards"]],
        "first_seed": profile.eval_seed,
        "eval_wall_s": result["wall_s"],
    }


def run_one(profile: Profile, task: str, policy: str, seed: int, data: Path) -> dict:
    """Train, evaluate (each mode cached) and time one (task, policy, seed); cached in result.json."""
    if done := finished(profile, task, policy, seed):
        return done
    run_dir = run_path(profile, task, policy, seed)
    stats = train(profile, task, policy, seed, data)
    checkpoint = checkpoint_of(profile, task, policy, seed)
    modes = {"default": {}} if policy == "act" else {m: {"latent_source": m} for m in QIL_MODES}
    evals = {}
    for mode, overrides in modes.items():
        out = run_dir / f"eval_{mode}"
        evals[mode] = cached(out.with_suffix(".json"), partial(evaluate, profile, task, checkpoint, out, overrides))
    runs = {mode: (checkpoint, {**profile.eval_overrides, **overrides}) for mode, overrides in modes.items()}
    latency = select_action_latency(runs, data, f"local/{data.name}")
    result = {"task": task, "policy": policy, "seed": seed, "train": stats, "eval": evals, "latency": latency}
    (run_dir / "result.json").write_text(json.dumps(result, indent=1))
    return result


def checkpoint_of(profile: Profile, task: str, policy: str, seed: int) -> Path:
    return run_path(profile, task, policy, seed) / "train" / "checkpoints" / "last" / "pretrained_model"


def paired_latency(qil: Profile, act: Profile, task: str, seed: int, measure: bool) -> dict | None:
    """`select_action` of QIL (both latent modes) and ACT for one task and training seed, timed in one process
    with the policies taking turns: each result.json's own timing ran in its run's session, hours apart on a
    machine whose speed drifts by tens of percent, so only these pairs make a QIL / ACT ratio. Cached beside
    QIL's run as {policy: {mode: timing}}; timed here if `measure` and both checkpoints are on disk, else
    None until then."""
    path = run_path(qil, task, "qil", seed).with_name(f"latency_seed{seed}.json")
    if path.is_file():
        return json.loads(path.read_text())
    checkpoints = {"act": checkpoint_of(act, task, "act", seed), "qil": checkpoint_of(qil, task, "qil", seed)}
    if not measure or not all(c.is_dir() for c in checkpoints.values()):
        return None
    runs = {("act", "default"): (checkpoints["act"], act.eval_overrides)}
    runs |= {("qil", m): (checkpoints["qil"], {**qil.eval_overrides, "latent_source": m}) for m in QIL_MODES}
    data = training_data(qil, task)
    print(f"[select_action] {task} seed {seed}: QIL and ACT taking turns", flush=True)
    paired = {}
    for (policy, mode), timing in select_action_latency(runs, data, f"local/{data.name}").items():
        paired.setdefault(policy, {})[mode] = timing
    path.write_text(json.dumps(paired, indent=1))
    return paired


def with_paired_latency(results: list[dict], owners: dict, measure: bool) -> list[dict]:
    """`results` with the latency of every (task, seed) both policies ran replaced by their paired timing
    (`paired_latency`), marked `latency_paired`; the rest keep their own run's timing, marked unpaired."""
    ran = {(r["task"], r["policy"], r["seed"]) for r in results}
    pairs = {
        (task, seed): paired_latency(owners[task, "qil", seed], owners[task, "act", seed], task, seed, measure)
        for task, policy, seed in ran
        if policy == "qil" and (task, "act", seed) in ran
    }
    out = []
    for r in results:
        paired = pairs.get((r["task"], r["seed"]))
        latency = paired[r["policy"]] if paired else r["latency"]
        out.append({**r, "latency": latency, "latency_paired": paired is not None})
    return out


def machine() -> dict:
    return {
        "cpu": platform.processor() or platform.machine(),
        "cores": psutil.cpu_count(),
        "memory_gb": round(psutil.virtual_memory().total / 2**30, 1),
        "python": platform.python_version(),
    }


def differs_only_in(profile: Profile, other: Profile, *fields: str) -> bool:
    """Whether `other` equals `profile` once `fields` take `profile`'s values."""
    return replace(other, **{f: getattr(profile, f) for f in fields}) == profile


def run_owner(profile: Profile, policy: str) -> Profile:
    """The profile whose run of `policy` `profile` reports: `profile.act_from` for ACT if it names one and
    differs only in name, tasks (`profile`'s among its own), QIL's arguments and training seeds (checked),
    else `profile` itself. A seed the other profile does not list is trained into its run directory,
    where its ACT runs live."""
    if policy != "act" or profile.act_from is None:
        return profile
    other = PROFILES[profile.act_from]
    fields = ("name", "tasks", "qil_args", "act_from", "train_seeds")
    if not differs_only_in(profile, other, *fields) or not set(profile.tasks) <= set(other.tasks):
        sys.exit(
            f"profile {other.name!r} differs from {profile.name!r} in more than QIL's arguments, training seeds "
            "and a subset of its tasks: ACT not shared"
        )
    return other


def planned_runs(profile: Profile, tasks: list[str], policies: list[str]) -> list[tuple[Profile, str, str, int]]:
    """(owner profile, task, policy, seed) of every run of `tasks` the report covers: the profile's own (ACT's
    from `profile.act_from`), then the runs it does not hold of the profiles in `profile.seeds_from` (same
    settings, checked): their other training seeds, and every seed of a task the profile lacks."""
    own_tasks = [t for t in tasks if t in profile.tasks]
    runs = [(run_owner(profile, p), t, p, s) for t in own_tasks for p in policies for s in profile.train_seeds]
    for name in profile.seeds_from:
        other = PROFILES[name]
        if not differs_only_in(profile, other, "name", "tasks", "train_seeds", "seeds_from"):
            sys.exit(f"profile {name!r} differs from {profile.name!r} in more than tasks and seeds: not pooled")
        for t in (t for t in tasks if t in other.tasks):
            own = set(profile.train_seeds) if t in profile.tasks else set()
            runs += [(run_owner(other, p), t, p, s) for p in policies for s in other.train_seeds if s not in own]
    return runs


def report_tasks(profile: Profile) -> list[str]:
    """The tasks the profile's report covers: its own, then those only its `seeds_from` profiles train."""
    tasks = list(profile.tasks)
    for name in profile.seeds_from:
        tasks += [t for t in PROFILES[name].tasks if t not in tasks]
    return tasks


def trains(profile: Profile, owner: Profile) -> bool:
    """Whether `--profile profile` trains a run `owner` holds: its own runs and its ACT runs in `act_from`'s
    directory; pooled seeds (`seeds_from`) are trained by their own profiles."""
    return owner is profile or owner.name == profile.act_from


def check_seeds(profile: Profile, seeds) -> None:
    """Exit naming the profile's training seeds if `seeds` holds any other."""
    if unknown := set(seeds) - set(profile.train_seeds):
        sys.exit(f"profile {profile.name!r} trains seeds {list(profile.train_seeds)}, not {sorted(unknown)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--profile", choices=sorted(PROFILES), default="cpu")
    parser.add_argument("--tasks", nargs="*", help="run only these of the profile's tasks (the report lists all)")
    parser.add_argument("--policies", nargs="*", choices=POLICIES, default=POLICIES)
    parser.add_argument(
        "--seeds", nargs="*", type=int, help="run only these of the profile's training seeds (the report lists all)"
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="write the results of the finished runs, run nothing (lists the rest)",
    )
    args = parser.parse_args()
    profile = PROFILES[args.profile]
    check_seeds(profile, args.seeds or ())
    tasks = report_tasks(profile)
    if unknown := set(args.tasks or ()) - set(tasks):
        sys.exit(f"profile {profile.name!r} reports tasks {tasks}, not {sorted(unknown)}")
    if profile.device == "cuda" and not args.report_only:
        import torch

        if not torch.cuda.is_available():
            sys.exit(f"profile {profile.name!r} needs a CUDA GPU and none is visible here: skipped.")
    results, missing, data = [], [], {}
    planned = planned_runs(profile, tasks, POLICIES)
    # the report covers every task, policy and seed whichever of them this call trains, so it never drops rows
    for owner, task, policy, seed in planned:
        if (
            policy in args.policies
            and task in (args.tasks or tasks)
            and trains(profile, owner)
            and not args.report_only
            and seed in (args.seeds or profile.train_seeds)
        ):
            data[owner.name, task] = data.get((owner.name, task)) or training_data(owner, task)
            done = run_one(owner, task, policy, seed, data[owner.name, task])
        else:
            done = finished(owner, task, policy, seed)
        if done:
            results.append(done)
        else:
            missing.append(f"{task} {policy} seed {seed}" + ("" if owner is profile else f" (profile {owner.name})"))
    if not results:
        sys.exit(f"profile {profile.name!r} has no finished runs yet: nothing to report.")
    owners = {(task, policy, seed): owner for owner, task, policy, seed in planned}
    results = with_paired_latency(results, owners, measure=not args.report_only)
    write_report(profile, results, machine(), HERE / "results", missing)


if __name__ == "__main__":
    main()

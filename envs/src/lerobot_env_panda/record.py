"""``lerobot-panda-record``: roll out a scripted expert and write a LeRobotDataset (v3).

    lerobot-panda-record --task StackCubes-v0 --episodes 30 --repo-id local/panda_stack_cubes \\
        --root /tmp/panda_stack_cubes [--seed 0 | --seed-list 3,17,42] [--obs-type pixels_agent_pos] \\
        [--object-offsets [--fine-offsets]] [--sort-distractors] [--action-type joint_pos] [--perturb-waypoints] \\
        [--no-pauses] [--grasp-misses] [--push-to-hub]

Only successful expert episodes are kept (the report says how many were discarded). Attempt
``i`` uses seed ``seed + i``, or the ``i``-th seed of ``--seed-list`` (layouts chosen by hand or by a
coverage criterion; a list used up before ``--episodes`` successes is an error); the next seed is
stored in ``meta/panda_recorder.json`` with each commit, so a resumed run never repeats one and
records what an uninterrupted run would have.
Frames hold the observation before the action, the action, and the task's instruction as
``task``; fps is the env's control rate. Camera frames are encoded as videos (LeRobot's
default codec). ``--perturb-waypoints`` records the perturbed expert (``experts.base``), its
misses drawn from the attempt's seed (a generator apart from the layout's, so the layouts are those
of the plain expert). ``--no-pauses`` records the expert without its in-place re-aims (the phases
marked ``pause``; the layouts are the same too). ``--grasp-misses`` records the expert that pinches off
the object's centre (``experts.base``), from a third generator of the attempt's seed.

Each episode is written by LeRobot into a staging mirror inside the root, finalized there, then
published into the root by renames and committed (see ``record_commit``), so the root loads
with every finished episode at every instant but one rename per episode (~0.2 ms), whatever
stops the recorder (nothing is fsynced, though: a power cut may lose more). Ctrl-C or SIGTERM
stops after the episode being written (the unfinished rollout is dropped). Rerunning with the
same ``--root`` repairs what an interrupted publish left and resumes up to ``--episodes``; a
root that holds another task, other features or another fps, that is not a dataset of this
recorder, or whose files contradict its commit record, is refused untouched.
"""

from __future__ import annotations

import argparse
import json
import logging
import re
import shutil
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from lerobot_env_panda.experts import make_expert
from lerobot_env_panda.panda_env import ACTION_NAMES, ACTION_TYPES, CONTROL_HZ, JOINT_NAMES, OBS_TYPES, PandaEnv
from lerobot_env_panda.record_commit import (
    STATE_FILE,
    UnrepairableRootError,
    commit,
    committed_record,
    private_datasets_cache,
    publish,
    read_state,
    repair,
    stage,
    write_json_atomically,
)
from lerobot_env_panda.scene import CAMERAS
from lerobot_env_panda.tasks import TASKS

logger = logging.getLogger(__name__)

ROBOT_TYPE = "franka_panda_sim"
MISSES_STREAM = 1  # the perturbed expert's generator: SeedSequence([seed, 1]), not the env's SeedSequence(seed)
GRASP_MISSES_STREAM = 2  # the grasp-miss expert's: SeedSequence([seed, 2])


class RecorderError(Exception):
    """A user-caused problem (bad argument, incompatible root); the message says what to change."""


def dataset_features(
    task: str,
    obs_type: str,
    width: int,
    height: int,
    object_offsets: bool = False,
    action_type: str = "joint_pos",
    sort_distractors: bool = False,
    fine_offsets: bool = False,
) -> dict[str, dict]:
    """LeRobotDataset features for a task recorded with ``obs_type`` (and the env's other options)."""
    action_names = list(ACTION_NAMES[action_type])
    features: dict[str, dict] = {
        "observation.state": {"dtype": "float32", "shape": (8,), "names": [*JOINT_NAMES, "gripper_opening"]},
        "action": {"dtype": "float32", "shape": (len(action_names),), "names": action_names},
    }
    if obs_type in ("state", "pixels_state"):
        names = list(TASKS[task].state_names(object_offsets, sort_distractors, fine_offsets))
        features["observation.environment_state"] = {"dtype": "float32", "shape": (len(names),), "names": names}
    if obs_type in ("pixels_agent_pos", "pixels_state"):
        for cam in CAMERAS:
            features[f"observation.images.{cam}"] = {
                "dtype": "video",
                "shape": (height, width, 3),
                "names": ["height", "width", "channels"],
            }
    return features


def to_frame(obs: dict[str, Any], action: np.ndarray, instruction: str) -> dict[str, Any]:
    """One dataset frame from an env observation and the action taken from it."""
    frame: dict[str, Any] = {"observation.state": obs["agent_pos"], "action": action, "task": instruction}
    if "environment_state" in obs:
        frame["observation.environment_state"] = obs["environment_state"]
    for cam, image in obs.get("pixels", {}).items():
        frame[f"observation.images.{cam}"] = image
    return frame


def play(env: PandaEnv, expert: Callable, obs: dict[str, Any], max_steps: int) -> tuple[list[dict[str, Any]], bool]:
    """Let ``expert`` drive from ``obs`` until success or ``max_steps``: its frames and whether it succeeded."""
    frames, success = [], False
    for _ in range(max_steps):
        action = expert(obs)
        frames.append(to_frame(obs, action, env.task_description))
        obs, _, success, _, _ = env.step(action)
        if success:
            break
    return frames, bool(success)


def rollout(
    env: PandaEnv, seed: int, max_steps: int, perturb: bool = False, pauses: bool = True, grasp_misses: bool = False
) -> tuple[list[dict[str, Any]], bool]:
    """One expert episode (perturbed if ``perturb``, without pause phases unless ``pauses``, pinching off
    centre if ``grasp_misses``): its frames and whether it succeeded within ``max_steps``."""
    obs, _ = env.reset(seed=seed)
    misses = np.random.default_rng([seed, MISSES_STREAM]) if perturb else None
    grasp = np.random.default_rng([seed, GRASP_MISSES_STREAM]) if grasp_misses else None
    return play(env, make_expert(env, misses=misses, pauses=pauses, grasp_misses=grasp), obs, max_steps)


class StopFlag:
    """Turns the first SIGINT/SIGTERM into a request to stop at the next safe point."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopFlag:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def _handle(self, signum: int, frame: object) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\nstopping after the current episode (press again to abort now)", file=sys.stderr)


def open_dataset(args: argparse.Namespace, features: dict[str, dict]) -> dict[str, Any]:
    """Create the dataset at ``args.root``, or check and repair the one there; return the recorder state."""
    root: Path = args.root
    if root.exists() and not (root / "meta" / "info.json").is_file():
        if any(root.iterdir()):
            raise RecorderError(f"`--root` {root} exists and is not a LeRobot dataset; choose a new directory")
        root.rmdir()
    if not root.exists():
        LeRobotDataset.create(
            args.repo_id, fps=CONTROL_HZ, features=features, root=root, robot_type=ROBOT_TYPE, use_videos=True
        ).finalize()
        state = {
            "task": args.task,
            "obs_type": args.obs_type,
            "next_seed": args.seed_list[0] if args.seed_list else args.seed,
            "discarded": 0,
            "perturb_waypoints": args.perturb_waypoints,
            "pauses": args.pauses,
            "grasp_misses": args.grasp_misses,
            "seed_list": args.seed_list,
        }
        commit(root, state)
        return state
    state = read_state(root)
    if not state:
        raise RecorderError(
            f"`--root` {root} holds a dataset without {STATE_FILE}, so lerobot-panda-record did not write it "
            "(or was killed while creating it); choose a new directory"
        )
    record = committed_record(root, state)
    check_compatible(root, args, features, state, record["info"])
    try:
        repair(root, record)
    except UnrepairableRootError as e:
        raise RecorderError(f"`--root` {root} cannot be resumed: {e}; record into a new directory") from e
    return state


def check_compatible(
    root: Path, args: argparse.Namespace, features: dict[str, dict], state: dict[str, Any], info: dict[str, Any]
) -> None:
    """Raise ``RecorderError`` unless the committed dataset at ``root`` can take more episodes of this run."""
    problems = []
    if state.get("task") != args.task:
        problems.append(f"task {state.get('task')!r} (asked {args.task!r})")
    # the expert and the layouts' seeds, each with what a root recorded before its option existed holds
    for key, default in (("perturb_waypoints", False), ("pauses", True), ("grasp_misses", False), ("seed_list", None)):
        if (recorded := state.get(key, default)) != (asked := getattr(args, key)):
            problems.append(f"{key} {recorded} (asked {asked})")
    if info.get("fps") != CONTROL_HZ:
        problems.append(f"fps {info.get('fps')} (env runs at {CONTROL_HZ})")
    stored = {k: (v["dtype"], list(v["shape"])) for k, v in info["features"].items() if k in features}
    wanted = {k: (v["dtype"], list(v["shape"])) for k, v in features.items()}
    if stored != wanted:
        problems.append(f"features {sorted(stored)} (asked {sorted(wanted)} for `--obs-type` {args.obs_type})")
    elif (key := "observation.environment_state") in features:
        names, asked = info["features"][key].get("names"), features[key]["names"]
        if list(names or []) != asked:  # same shape, other layout: `--sort-distractors` differs
            problems.append(f"{key} names {names} (asked {asked})")
    if problems:
        raise RecorderError(f"`--root` {root} holds an incompatible dataset: " + "; ".join(problems))


def following(state: dict[str, Any], seed: int) -> int | None:
    """The seed of the attempt after ``seed``'s: the next consecutive one, or the seed list's next (None at its end)."""
    seeds = state.get("seed_list")
    if seeds is None:
        return seed + 1
    index = seeds.index(seed) + 1
    return seeds[index] if index < len(seeds) else None


def write_episode(
    staged: LeRobotDataset, frames: list[dict[str, Any]], root: Path, state: dict[str, Any], seed: int
) -> None:
    """Write one episode into the staging mirror ``staged``, finalize it, publish it into ``root``, commit.

    Finalizing writes the parquet footers (LeRobot writes them only then); ``staged`` must be
    resumed to take another episode.
    """
    for frame in frames:
        staged.add_frame(frame)
    staged.save_episode()
    staged.finalize()
    publish(root, staged.root)
    state["next_seed"] = following(state, seed)
    commit(root, state)


def reopen(repo_id: str, staging: Path, datasets_cache: Path) -> LeRobotDataset:
    """Resume the staging mirror for its next episode, dropping the last resume's cached arrow copies."""
    shutil.rmtree(datasets_cache)
    datasets_cache.mkdir()
    return LeRobotDataset.resume(repo_id, root=staging)


def record(args: argparse.Namespace) -> dict[str, Any]:
    """Record until the dataset holds ``args.episodes`` episodes or a stop is requested."""
    features = dataset_features(
        args.task,
        args.obs_type,
        args.width,
        args.height,
        args.object_offsets,
        args.action_type,
        args.sort_distractors,
        args.fine_offsets,
    )
    with StopFlag() as stop:
        state = open_dataset(args, features)
        staging = stage(args.root)
        try:
            with private_datasets_cache(staging) as datasets_cache:
                return record_through(staging, datasets_cache, args, state, stop)
        finally:
            shutil.rmtree(staging)


def record_through(
    staging: Path, datasets_cache: Path, args: argparse.Namespace, state: dict[str, Any], stop: StopFlag
) -> dict[str, Any]:
    """The recording loop of :func:`record`, writing through the staging mirror ``staging``."""
    dataset = LeRobotDataset.resume(args.repo_id, root=staging)
    env = PandaEnv(
        args.task,
        obs_type=args.obs_type,
        observation_width=args.width,
        observation_height=args.height,
        object_offsets=args.object_offsets,
        action_type=args.action_type,
        sort_distractors=args.sort_distractors,
        fine_offsets=args.fine_offsets,
    )
    start_count = dataset.meta.total_episodes
    started = time.perf_counter()
    discarded_now = 0
    try:
        with tqdm(total=args.episodes, initial=start_count, desc=args.task, unit="ep") as bar:
            while dataset.meta.total_episodes < args.episodes and not stop.requested:
                seed = state["next_seed"]
                if seed is None:  # `--seed-list` used up
                    break
                frames, success = rollout(
                    env, seed, args.max_steps, args.perturb_waypoints, args.pauses, args.grasp_misses
                )
                if stop.requested:
                    break
                if not success:
                    state["next_seed"], state["discarded"] = following(state, seed), state["discarded"] + 1
                    discarded_now += 1
                    write_json_atomically(args.root / STATE_FILE, state)
                    logger.warning("seed %d: the expert failed; episode discarded", seed)
                    continue
                write_episode(dataset, frames, args.root, state, seed)
                bar.update(1)
                if dataset.meta.total_episodes < args.episodes and not stop.requested:
                    dataset = reopen(args.repo_id, staging, datasets_cache)
    finally:
        dataset.finalize()
        env.close()
    return {
        "root": str(args.root),
        "episodes": dataset.meta.total_episodes,
        "recorded_now": dataset.meta.total_episodes - start_count,
        "discarded_now": discarded_now,
        "discarded_total": state["discarded"],
        "next_seed": state["next_seed"],
        "seconds": round(time.perf_counter() - started, 2),
        "stopped_early": dataset.meta.total_episodes < args.episodes,
        "seeds_used_up": state["next_seed"] is None and dataset.meta.total_episodes < args.episodes,
    }


def seed_list(text: str) -> list[int]:
    """``--seed-list``'s value: distinct non-negative integers, comma-separated."""
    try:
        seeds = [int(item) for item in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of integers") from None
    if min(seeds) < 0 or len(set(seeds)) < len(seeds):
        raise argparse.ArgumentTypeError(f"{text!r} must hold distinct non-negative seeds")
    return seeds


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", required=True, help=f"one of {sorted(TASKS)}")
    parser.add_argument("--episodes", type=int, required=True, help="successful episodes wanted in the dataset")
    parser.add_argument("--repo-id", required=True, help="dataset id, 'user/name'")
    parser.add_argument("--root", type=Path, required=True, help="dataset directory (created or resumed)")
    seeds = parser.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=0, help="seed of the first attempt (attempt i: seed + i)")
    seeds.add_argument(
        "--seed-list",
        type=seed_list,
        help="comma-separated seeds to attempt in this order (attempt i: the i-th)",
    )
    parser.add_argument("--obs-type", default="pixels_agent_pos", help=f"one of {OBS_TYPES}")
    parser.add_argument("--width", type=int, default=128, help="camera image width")
    parser.add_argument("--height", type=int, default=128, help="camera image height")
    parser.add_argument(
        "--object-offsets",
        action="store_true",
        help="environment_state also holds the moved object's offsets from the grip site and from its goal",
    )
    parser.add_argument(
        "--fine-offsets",
        action="store_true",
        help="with --object-offsets: environment_state also holds tanh(offset / 1 cm) of each offset",
    )
    parser.add_argument(
        "--sort-distractors",
        action="store_true",
        help="environment_state lists RingInsertion's green and blue rings and stands by position, not colour",
    )
    parser.add_argument(
        "--action-type",
        default="joint_pos",
        help=f"one of {ACTION_TYPES}: joint targets (the paper's) or the grip site's pose, solved by the env's IK",
    )
    parser.add_argument(
        "--perturb-waypoints",
        action="store_true",
        help="the expert misses some waypoints by a few cm at random and corrects, so the demos show corrections",
    )
    parser.add_argument(
        "--no-pauses",
        dest="pauses",
        action="store_false",
        help="the expert skips its in-place re-aims (RingInsertion's align phases); the next move re-aims instead",
    )
    parser.add_argument(
        "--grasp-misses",
        action="store_true",
        help="the expert pinches the object up to 15 mm off its centre at random (RingInsertion) and aims from there",
    )
    parser.add_argument("--max-steps", type=int, default=300, help="time limit of an expert episode")
    parser.add_argument("--push-to-hub", action="store_true", help="push the dataset to the Hub at the end")
    args = parser.parse_args(argv)
    if args.task not in TASKS:
        parser.error(f"`--task` {args.task!r} is unknown; choose one of {sorted(TASKS)}")
    if args.obs_type not in OBS_TYPES:
        parser.error(f"`--obs-type` {args.obs_type!r} is unknown; choose one of {OBS_TYPES}")
    if args.action_type not in ACTION_TYPES:
        parser.error(f"`--action-type` {args.action_type!r} is unknown; choose one of {ACTION_TYPES}")
    if args.fine_offsets and not args.object_offsets:
        parser.error("`--fine-offsets` magnifies the object offsets: it needs `--object-offsets`")
    if args.episodes < 1:
        parser.error(f"`--episodes` ({args.episodes}) must be >= 1")
    if args.seed_list and len(args.seed_list) < args.episodes:
        parser.error(f"`--seed-list` holds {len(args.seed_list)} seeds, fewer than `--episodes` ({args.episodes})")
    if not re.fullmatch(r"[\w.-]+/[\w.-]+", args.repo_id):
        parser.error(f"`--repo-id` {args.repo_id!r} must look like 'user/name'")
    if min(args.width, args.height) < 8:
        parser.error(f"`--width`x`--height` ({args.width}x{args.height}) must be at least 8x8")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    try:
        report = record(args)
    except RecorderError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    print(json.dumps(report, indent=2))
    if report["seeds_used_up"]:
        print(
            f"error: `--seed-list` is used up with {report['episodes']} of {args.episodes} episodes "
            f"({report['discarded_total']} discarded): record into a new root with more seeds",
            file=sys.stderr,
        )
        sys.exit(1)
    if report["stopped_early"]:
        print(f"stopped early: rerun the same command to resume to {args.episodes} episodes", file=sys.stderr)
        sys.exit(130)
    if args.push_to_hub:
        LeRobotDataset(args.repo_id, root=args.root).push_to_hub()


if __name__ == "__main__":
    main()

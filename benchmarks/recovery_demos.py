"""Recovery demos for RingInsertion-v0, HG-DAgger style (Kelly et al., 2019): a checkpoint drives, the
scripted expert takes over once the held ring comes down near the peg, and what the expert does from that
state on (its own phases from `lower`: re-centre the ring over the peg, insert, release, retreat) is kept
as a new episode when it inserts the ring.

The policies lose the ring in the last centimetres of the descent ("Where RingInsertion fails" in the
README), in states the clean demos never visit (the expert's ring is centred before it comes down), so
these episodes label exactly those states with the expert's correction. Every demo layout is rolled out
once per handover height (`--heights`, ring bottom above the peg top, mm); the rollouts use only the
demos' seeds, so the result adds no layout the demos did not have. The output is the demos and the
recovery episodes in one LeRobotDataset (LeRobot's `aggregate_datasets`), written to a temporary
directory and renamed into place when complete.

    python benchmarks/recovery_demos.py --checkpoint <pretrained_model> --demos <30-demo root> --out <root>
"""

import argparse
import collections
import json
import shutil
import sys
from functools import partial
from pathlib import Path

import numpy as np
from lerobot.datasets.aggregate import aggregate_datasets
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.import_utils import register_third_party_plugins

register_third_party_plugins()
from lerobot_env_panda.experts.base import WaypointExpert, phases_from  # noqa: E402
from lerobot_env_panda.experts.ring_insertion import ring_insertion_phases  # noqa: E402
from lerobot_env_panda.panda_env import CONTROL_HZ  # noqa: E402
from lerobot_env_panda.record import ROBOT_TYPE, dataset_features, play  # noqa: E402
from lerobot_env_panda.tasks.ring_insertion import PEG_TOP, RING_HALF_HEIGHT  # noqa: E402
from rollout import roll_out_sets, steps  # noqa: E402

HERE = Path(__file__).parent
TASK = "RingInsertion-v0"
CLOSED = 0.5  # gripper command below this closes the fingers
NEAR_AXIS = 0.03  # hand over only a ring within this horizontal distance (m) of the peg's axis
RECOVERY_STEPS = 80  # the expert's phases from `lower` take 54 control steps


def handover_episode(policy, pre, post, env, seed: int, height: float) -> dict:
    """Let the policy drive from `env.reset(seed)` until its held ring's bottom is within `height` (m)
    above the peg top near the axis, then the expert; its frames if it inserts the ring."""
    for step in steps(policy, pre, post, env, seed):
        action, info, state, obs = step
        above = state["ring_pos"][2] - RING_HALF_HEIGHT - PEG_TOP
        offset = float(np.linalg.norm(state["ring_pos"][:2] - state["peg_pos"][:2]))
        if info["subtasks"]["ring_picked"] and action[7] < CLOSED and above <= height and offset < NEAR_AXIS:
            break
        if info["is_success"]:
            return {"seed": seed, "outcome": "policy inserted first", "frames": []}
    else:
        return {"seed": seed, "outcome": "never near the peg", "frames": []}
    # The expert's own phases from `lower` plan from where the ring sits in the fingers when each begins.
    expert = WaypointExpert(env.unwrapped, phases_from(ring_insertion_phases(), "lower"), gripper=float(action[7]))
    frames, success = play(env.unwrapped, expert, obs, RECOVERY_STEPS)
    outcome = "recovered" if success else "expert failed"
    start = {"offset_mm": 1000 * offset, "above_mm": 1000 * float(above)}
    return {"seed": seed, "outcome": outcome, "frames": frames if success else [], **start}


def write_episodes(root: Path, episodes: list[dict]) -> None:
    ds = LeRobotDataset.create(
        "local/recovery",
        fps=CONTROL_HZ,
        features=dataset_features(TASK, "state", 0, 0),
        root=root,
        robot_type=ROBOT_TYPE,
        use_videos=False,
    )
    for episode in episodes:
        for frame in episode["frames"]:
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()


def build(checkpoint: str, demos: Path, out: Path, seeds: range, heights_mm: list[float], overrides: dict) -> dict:
    """Roll out, keep the recovered episodes and write demos + recovery episodes to `out`."""
    runs = {}
    for h in heights_mm:
        episode = partial(handover_episode, height=h / 1000)
        runs.update(roll_out_sets(checkpoint, TASK, episode, {f"handover at {h:g} mm": seeds}, overrides))
    kept = [e for eps in runs.values() for e in eps if e["frames"]]
    if not kept:
        raise SystemExit("no recovery episode was kept: the expert never recovered from the policy's states")
    work = out.with_name(out.name + ".partial")
    shutil.rmtree(work, ignore_errors=True)
    write_episodes(work / "recovery", kept)
    aggregate_datasets(
        ["local/demos", "local/recovery"], f"local/{out.name}", roots=[demos, work / "recovery"], aggr_root=work / "all"
    )
    (work / "all").rename(out)
    shutil.rmtree(work)
    return {
        "checkpoint": checkpoint,
        "overrides": overrides,
        "outcomes": {name: dict(collections.Counter(e["outcome"] for e in eps)) for name, eps in runs.items()},
        "kept_episodes": len(kept),
        "kept_frames": sum(len(e["frames"]) for e in kept),
        "handover_offset_mm_median": {
            name: float(np.median([e["offset_mm"] for e in eps if e["frames"]] or [np.nan]))
            for name, eps in runs.items()
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True, help="pretrained_model directory of the driving policy")
    parser.add_argument("--demos", type=Path, required=True, help="root of the demos (seeds 0..N-1)")
    parser.add_argument("--out", type=Path, required=True, help="new dataset root: demos + recovery episodes")
    parser.add_argument("--demo-seeds", type=int, default=30, help="the demos used seeds 0..N-1")
    parser.add_argument("--heights", type=float, nargs="+", default=[40.0, 20.0, 5.0], help="handover heights, mm")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="policy config override")
    parser.add_argument("--name", help="also write the summary to results/recovery_demos_<name>.json")
    args = parser.parse_args()
    if args.out.exists():
        sys.exit(f"error: `--out` {args.out} exists; remove it or choose another directory")
    overrides = {k: json.loads(v) for k, v in (item.split("=", 1) for item in args.set)}
    summary = build(args.checkpoint, args.demos, args.out, range(args.demo_seeds), args.heights, overrides)
    for path in [args.out / "meta"] + ([HERE / "results"] if args.name else []):
        name = f"recovery_demos_{args.name}.json" if path.name == "results" else "recovery_demos.json"
        (path / name).write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()

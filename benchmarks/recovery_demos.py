"""Recovery demos for RingInsertion-v0, HG-DAgger style (Kelly et al., 2019): a checkpoint drives, the
scripted expert takes over at a handover point, and what the expert does from that state on (its own
phases from there) is kept as a new episode when it inserts the ring.

The policies lose the ring in the last centimetres of the descent ("Where RingInsertion fails" in
benchmarks/README.md), in states the clean demos never visit (the expert's ring is centred before it comes down), so
these episodes label exactly those states with the expert's correction. Handovers:

- near the peg (`--heights`, ring bottom above the peg top, mm): the held ring within 3 cm of the axis;
  the expert plays its phases from `lower` (re-centre the ring from where it sits in the fingers, insert,
  release);
- at the grasp (`--grasp`): the open hand on its way down within 5 cm of the ring; the expert plays its
  phases from `descend` (pinch, lift, carry, insert), so it also labels the aim over the peg.

Every layout is rolled out once per handover: the demos' seeds, and with `--new-layouts START COUNT`
layouts the demos do not have (the expert labels the policy's states there too, as DAgger allows). The
output is the demos and the recovery episodes in one LeRobotDataset (LeRobot's `aggregate_datasets`),
written to a temporary directory and renamed into place when complete.

    python benchmarks/recovery_demos.py --checkpoint <pretrained_model> --demos <30-demo root> --out <root>
"""

import argparse
import collections
import json
import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
from lerobot.datasets.aggregate import aggregate_datasets
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.import_utils import register_third_party_plugins

register_third_party_plugins()
from lerobot_env_panda.experts.base import WaypointExpert, phases_from  # noqa: E402
from lerobot_env_panda.experts.ring_insertion import GRASP_Z, ring_insertion_phases  # noqa: E402
from lerobot_env_panda.panda_env import CONTROL_HZ  # noqa: E402
from lerobot_env_panda.record import ROBOT_TYPE, dataset_features, play  # noqa: E402
from lerobot_env_panda.tasks.ring_insertion import PEG_TOP, RING_HALF_HEIGHT  # noqa: E402
from measure import CLOSED, checkpoint_offsets  # noqa: E402
from rollout import roll_out_sets, steps  # noqa: E402

HERE = Path(__file__).parent
TASK = "RingInsertion-v0"
NEAR_AXIS = 0.03  # hand over only a ring within this horizontal distance (m) of the peg's axis
NEAR_RING = 0.05  # ... or an open hand within this horizontal distance (m) of the ring
GRASP_HANDOVER_Z = GRASP_Z + 0.06  # ... once the hand is down to this height (m), high enough to move sideways


@dataclass(frozen=True)
class Handover:
    """Where the expert takes over: `ready(action, info, state)` (state: the env's privileged state) says
    when; the expert then plays its phases from `phase`, for at most `steps` steps."""

    name: str
    phase: str
    steps: int
    ready: Callable[[np.ndarray, dict, dict], bool]


def near_peg(height: float) -> Handover:
    """The held ring's bottom within `height` (m) above the peg top, near its axis (54 expert steps)."""

    def ready(action: np.ndarray, info: dict, state: dict) -> bool:
        above = state["ring_pos"][2] - RING_HALF_HEIGHT - PEG_TOP
        held = info["subtasks"]["ring_picked"] and action[-1] < CLOSED
        return held and above <= height and offset(state, "peg_pos") < NEAR_AXIS

    return Handover(f"handover at {1000 * height:g} mm", "lower", 80, ready)


def at_grasp() -> Handover:
    """The open hand coming down near the ring before it is picked (133 expert steps)."""

    def ready(action: np.ndarray, info: dict, state: dict) -> bool:
        reaching = not info["subtasks"]["ring_picked"] and action[-1] >= CLOSED
        return reaching and state["grip_pos"][2] < GRASP_HANDOVER_Z and offset(state, "grip_pos") < NEAR_RING

    return Handover("handover at the grasp", "descend", 150, ready)


def offset(state: dict, to: str) -> float:
    """Horizontal distance (m) of the red ring from `state[to]`."""
    return float(np.linalg.norm(state["ring_pos"][:2] - state[to][:2]))


def handover_episode(policy, pre, post, env, seed: int, handover: Handover) -> dict:
    """Let the policy drive from `env.reset(seed)` until `handover` is ready, then the expert; its frames
    if it inserts the ring."""
    for step in steps(policy, pre, post, env, seed):
        action, info, state, obs = step
        if handover.ready(action, info, state):
            break
        if info["is_success"]:
            return {"seed": seed, "outcome": "policy inserted first", "frames": []}
    else:
        return {"seed": seed, "outcome": "never ready for the handover", "frames": []}
    # The expert's phases plan from where the ring (or the hand) really is when each begins.
    phases = phases_from(ring_insertion_phases(), handover.phase)
    expert = WaypointExpert(env.unwrapped, phases, gripper=float(action[-1]))
    frames, success = play(env.unwrapped, expert, obs, handover.steps)
    outcome = "recovered" if success else "expert failed"
    start = {"ring_to_peg_mm": 1000 * offset(state, "peg_pos"), "hand_to_ring_mm": 1000 * offset(state, "grip_pos")}
    return {"seed": seed, "outcome": outcome, "frames": frames if success else [], **start}


def write_recoveries(root: Path, episodes: list[dict], offsets: dict[str, bool]) -> None:
    """The recovered `episodes` (their rolled-out frames) as a dataset at `root`, with the env's offset options
    `offsets` (the demos edited as arrays go through `lerobot_env_panda.episodes` instead)."""
    ds = LeRobotDataset.create(
        "local/recovery",
        fps=CONTROL_HZ,
        features=dataset_features(TASK, "state", 0, 0, **offsets),
        root=root,
        robot_type=ROBOT_TYPE,
        use_videos=False,
    )
    for episode in episodes:
        for frame in episode["frames"]:
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()


def build(
    checkpoint: str, demos: Path, out: Path, seeds: list[int], handovers: list[Handover], overrides: dict
) -> dict:
    """Roll out, keep the recovered episodes and write demos + recovery episodes to `out`."""
    runs = {}
    for handover in handovers:
        episode = partial(handover_episode, handover=handover)
        runs.update(roll_out_sets(checkpoint, TASK, episode, {handover.name: seeds}, overrides))
    kept = [e for eps in runs.values() for e in eps if e["frames"]]
    if not kept:
        raise SystemExit("no recovery episode was kept: the expert never recovered from the policy's states")
    work = out.with_name(out.name + ".partial")
    shutil.rmtree(work, ignore_errors=True)
    write_recoveries(work / "recovery", kept, checkpoint_offsets(checkpoint, TASK))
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
        "layouts": len(seeds),
        **{
            f"{key}_median": {
                name: float(np.median([e[key] for e in eps if e["frames"]] or [np.nan])) for name, eps in runs.items()
            }
            for key in ("ring_to_peg_mm", "hand_to_ring_mm")
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True, help="pretrained_model directory of the driving policy")
    parser.add_argument("--demos", type=Path, required=True, help="root of the demos (seeds 0..N-1)")
    parser.add_argument("--out", type=Path, required=True, help="new dataset root: demos + recovery episodes")
    parser.add_argument("--demo-seeds", type=int, default=30, help="the demos used seeds 0..N-1")
    parser.add_argument("--heights", type=float, nargs="+", default=[40.0, 20.0, 5.0], help="handover heights, mm")
    parser.add_argument("--grasp", action="store_true", help="also hand over at the grasp, once per layout")
    parser.add_argument(
        "--new-layouts", type=int, nargs=2, default=(0, 0), metavar=("START", "COUNT"), help="also these seeds"
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="policy config override")
    parser.add_argument("--name", help="also write the summary to results/recovery_demos_<name>.json")
    args = parser.parse_args()
    if args.out.exists():
        sys.exit(f"error: `--out` {args.out} exists; remove it or choose another directory")
    overrides = {k: json.loads(v) for k, v in (item.split("=", 1) for item in args.set)}
    start, count = args.new_layouts
    if start < args.demo_seeds and count:
        sys.exit(f"error: `--new-layouts` start {start} repeats the demos' seeds 0..{args.demo_seeds - 1}")
    seeds = [*range(args.demo_seeds), *range(start, start + count)]
    handovers = [near_peg(h / 1000) for h in args.heights] + ([at_grasp()] if args.grasp else [])
    summary = build(args.checkpoint, args.demos, args.out, seeds, handovers, overrides)
    for path in [args.out / "meta"] + ([HERE / "results"] if args.name else []):
        name = f"recovery_demos_{args.name}.json" if path.name == "results" else "recovery_demos.json"
        (path / name).write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()

"""Demos plus other demos' segments from the pinch (or the lift) on: the placement from pinches the demos do not show.

In closed loop the policies bring RingInsertion's ring to the peg 5.6-8.8 mm off the grip site (median, 15-21
mm at most), where the plain expert's ring sits at most 6 mm off it, and their hand does not make up for it
("The ring's place in the hand" in benchmarks/README.md). Demos by the
expert that pinches off-centre on purpose (`lerobot-panda-record --grasp-misses`) show the aim from there, but
their approach to the ring carries the random miss too, so a policy trained on them pinches less precisely.
This keeps the approach of the plain demos and takes from the other demos only what follows the pinch: each
from its first frame with the gripper commanded closed (`--start pinch`) or with the ring lifted off the table
(`--start lift`, after the fingers have closed) to its end, a true demo of the rest of the task from that
state (as `placing_copies.py`'s segments). From the pinch on, the segments also show the fingers closing
with the hand off the ring's centre, which the policy may take as a reason to close there.

    python benchmarks/pinch_segments.py --demos <plain demos root> --other <grasp-miss demos root> --out <root> \
        [--start lift]

`--in-hand ROOT ...` only prints where the ring sits in the hand in datasets with the offsets: its centre's
horizontal distance from the grip site on the frames it is lifted, median, p90 and max.
"""

import argparse
from pathlib import Path

import numpy as np
from lerobot.utils.constants import ACTION, OBS_ENV_STATE
from lerobot_env_panda.episodes import read_episodes, write_episodes
from measure import CLOSED
from tqdm import tqdm

LIFTED_Z = 0.05  # m: the ring's centre this high is off the table (it rests at 8 mm)
LIFT_START_Z = 0.02  # m: a segment `--start lift` begins with the ring's centre this high, held in the air
STARTS = ("pinch", "lift")


def segment_start(episode: dict[str, np.ndarray], names: list[str], start: str) -> int:
    """An episode's first frame that commands the gripper closed (`start` "pinch") or holds the ring lifted
    (`start` "lift")."""
    if start == "pinch":
        frames = np.flatnonzero(episode[ACTION][:, -1] < CLOSED)
    else:
        frames = np.flatnonzero(episode[OBS_ENV_STATE][:, names.index("red_ring_pos_z")] > LIFT_START_Z)
    if not len(frames):
        raise SystemExit(f"an episode never reaches its {start}: not a finished RingInsertion demo")
    return int(frames[0])


def write_pinch_segments(demos: Path, out: Path, other: Path, start: str = "pinch") -> dict:
    """Write the episodes of `demos`, then each episode of `other` from its `start` ("pinch" or "lift") on, to
    `out` (through `.partial`). The two datasets must hold the same features."""
    if start not in STARTS:
        raise SystemExit(f"the segments start at one of {STARTS}, not {start!r}")
    source, keys, episodes = read_episodes(demos)
    other_source, other_keys, others = read_episodes(other)
    if other_keys != keys or other_source.meta.features[OBS_ENV_STATE] != source.meta.features[OBS_ENV_STATE]:
        raise SystemExit(f"{other} holds other features than {demos}: its segments would not fit beside them")
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    segments = [{k: v[segment_start(e, names, start) :] for k, v in e.items()} for e in others]
    write_episodes(out, source, keys, tqdm([*episodes, *segments], desc=f"demos, then {start} segments", unit="ep"))
    return {
        "episodes": len(episodes) + len(segments),
        "frames": sum(len(e[ACTION]) for e in episodes) + sum(len(s[ACTION]) for s in segments),
        "segment_frames_mean": float(np.mean([len(s[ACTION]) for s in segments])),
    }


def in_hand_mm(root: Path) -> dict:
    """The ring's horizontal distance from the grip site (mm) on a RingInsertion dataset's lifted frames."""
    source, _, episodes = read_episodes(root)
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    if "red_ring_from_grip_x" not in names:
        raise SystemExit(f"{root} has no object offsets (`red_ring_from_grip_x`): record it with --object-offsets")
    state = np.concatenate([e[OBS_ENV_STATE] for e in episodes])
    g, z = names.index("red_ring_from_grip_x"), names.index("red_ring_pos_z")
    mm = 1000 * np.linalg.norm(state[state[:, z] > LIFTED_Z, g : g + 2], axis=1)
    quantiles = {"median": 50, "p90": 90, "max": 100}
    return {"frames": len(mm), **{k: round(float(np.percentile(mm, q)), 2) for k, q in quantiles.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=Path, help="root of the demos kept whole")
    parser.add_argument("--other", type=Path, help="root of the demos whose pinch segments join them")
    parser.add_argument("--out", type=Path, help="root to write (must not exist)")
    parser.add_argument("--start", choices=STARTS, default="pinch", help="where the other demos' segments begin")
    parser.add_argument("--in-hand", type=Path, nargs="+", metavar="ROOT", help="only print where the ring sits")
    args = parser.parse_args()
    if args.in_hand:
        for root in args.in_hand:
            print(root, in_hand_mm(root))
        return
    if not (args.demos and args.other and args.out):
        parser.error("--demos, --other and --out are required unless --in-hand")
    if args.out.exists():
        raise SystemExit(f"{args.out} exists: not overwritten")
    print(write_pinch_segments(args.demos, args.out, args.other, args.start))


if __name__ == "__main__":
    main()

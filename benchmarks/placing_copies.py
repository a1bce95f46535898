"""Demos plus copies of each one's placing segment: the frames a placement is decided on, seen more often.

On RingInsertion both policies fit the placing frames (the ring lifted within 3 cm of its peg's axis) 4-6
mm off sideways, on their own training frames as on new ones, about the peg's clearance ("The fit is
coarser than the clearance" in benchmarks/README.md): the fit is short there, not over-fitted, and those
frames are about a third of each demo. A copy of an episode from its first placing frame to its end
(`fit_error.placing_mask`) is a true demo of the rest of the task from that state, so training on the
demos plus such copies samples the placement more often without changing any label or observation.

    python benchmarks/placing_copies.py --task RingInsertion-v0 --demos <demos root> --out <root> --copies 4
"""

from pathlib import Path

import numpy as np
from demo_copies import copies_parser, parse_copies_args
from fit_error import PLACING, placing_mask
from lerobot.utils.constants import OBS_ENV_STATE
from lerobot_env_panda.episodes import read_episodes, write_episodes
from tqdm import tqdm


def placing_start(task: str, names: list[str], env_state: np.ndarray) -> int:
    """The first frame of an episode's `environment_state` (frames, dims) on which it is placing."""
    placing = np.flatnonzero(placing_mask(task, names, env_state))
    if not len(placing):
        raise SystemExit(f"an episode of {task} never places its object: not a finished demo")
    return int(placing[0])


def write_placing_copies(task: str, demos: Path, out: Path, copies: int) -> dict:
    """Write the demos, then `copies` times each demo's placing segment, to `out` (through `.partial`)."""
    if task not in PLACING:
        raise SystemExit(f"--task must be one of {list(PLACING)} (the tasks with a placing phase), not {task!r}")
    if copies < 1:
        raise SystemExit(f"--copies must be at least 1, not {copies}")
    source, keys, episodes = read_episodes(demos)
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    segments = [{k: v[placing_start(task, names, e[OBS_ENV_STATE]) :] for k, v in e.items()} for e in episodes]
    sets = tqdm(range(copies + 1), desc="demos, then placing copies", unit="set")
    write_episodes(out, source, keys, (e for copy in sets for e in (segments if copy else episodes)))
    return {
        "episodes": len(episodes) * (copies + 1),
        "frames": sum(len(e[OBS_ENV_STATE]) for e in episodes) + copies * sum(len(s[OBS_ENV_STATE]) for s in segments),
        "placing_frames_per_demo": float(np.mean([len(s[OBS_ENV_STATE]) for s in segments])),
    }


def main() -> None:
    parser = copies_parser(
        __doc__, "root of a state demos dataset of that task", "copies of each demo's placing segment"
    )
    parser.add_argument("--task", required=True, help=f"the demos' task, of {list(PLACING)}")
    args = parse_copies_args(parser)
    print(write_placing_copies(args.task, args.demos, args.out, args.copies))


if __name__ == "__main__":
    main()

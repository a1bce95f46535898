"""Read a state demos dataset as numpy episodes and write edited episodes to a new one, safely.

The copy-making scripts (`distractor_copies.py`, `placing_copies.py`, `warp_copies.py`) share this and their
command-line arguments: they change what the episodes hold, not how a LeRobotDataset is read or written.
"""

import argparse
import shutil
from collections.abc import Iterable
from pathlib import Path

import datasets
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.import_utils import register_third_party_plugins

register_third_party_plugins()
from lerobot_env_panda.panda_env import CONTROL_HZ  # noqa: E402
from lerobot_env_panda.record import ROBOT_TYPE  # noqa: E402


def copies_parser(doc: str, demos_help: str, copies_help: str) -> argparse.ArgumentParser:
    """The copy scripts' shared arguments: `--demos`, `--out` (a root that must not exist, refused by
    `parse_copies_args`) and `--copies`."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=Path, required=True, help=demos_help)
    parser.add_argument("--out", type=Path, required=True, help="root to write (must not exist)")
    parser.add_argument("--copies", type=int, default=4, help=copies_help)
    return parser


def parse_copies_args(parser: argparse.ArgumentParser) -> argparse.Namespace:
    """The parsed arguments; an existing `--out` is refused before any work, so no dataset is overwritten."""
    args = parser.parse_args()
    if args.out.exists():
        raise SystemExit(f"{args.out} exists: not overwritten")
    return args


def read_episodes(demos: Path) -> tuple[LeRobotDataset, list[str], list[dict[str, np.ndarray]]]:
    """The dataset, its float32 feature keys and one {key: (frames, dims) array} per episode.
    Refuses a dataset of several tasks: the copies are written under its one task, and a root that is not a
    dataset, which LeRobot would otherwise look for on the Hub."""
    if not (Path(demos) / "meta" / "info.json").is_file():
        raise SystemExit(f"{demos} is not a LeRobotDataset root (no meta/info.json)")
    source = LeRobotDataset("local/demos", root=demos)
    if len(source.meta.tasks) != 1:
        raise SystemExit(f"{demos} holds {len(source.meta.tasks)} tasks: the copies need demos of one")
    keys = [k for k, ft in source.meta.features.items() if ft["dtype"] == "float32" and k != "timestamp"]
    table = source.hf_dataset.with_format("numpy")
    columns = {k: np.asarray(table[k]) for k in keys}  # each column read once, not once per episode
    episode_index = np.asarray(table["episode_index"])
    episodes = [{k: column[episode_index == e] for k, column in columns.items()} for e in np.unique(episode_index)]
    return source, keys, episodes


def write_episodes(out: Path, source: LeRobotDataset, keys: list[str], episodes: Iterable[dict]) -> None:
    """Write `episodes` ({key: (frames, dims)} each, in order) as a dataset at `out` with `source`'s features
    and task, through a `.partial` directory renamed into place when complete: an interrupted run leaves
    no half dataset where a finished one is looked for."""
    work = out.with_name(out.name + ".partial")
    shutil.rmtree(work, ignore_errors=True)
    ds = LeRobotDataset.create(
        f"local/{out.name}",
        fps=CONTROL_HZ,
        features={k: source.meta.features[k] for k in keys},
        root=work,
        robot_type=ROBOT_TYPE,
        use_videos=False,
    )
    task = source.meta.tasks.index[0]
    datasets.disable_progress_bars()  # one bar per saved episode otherwise
    for episode in episodes:
        for i in range(len(episode[keys[0]])):
            ds.add_frame({**{k: episode[k][i] for k in keys}, "task": task})
        ds.save_episode()
    ds.finalize()
    work.rename(out)


def repeat_demos(demos: Path, out: Path, times: int) -> None:
    """`demos` written `times` times over into one dataset at `out`: the same episodes sampled `times` as often
    beside data joined to them later (a recovery profile's episodes)."""
    if times < 2:
        raise SystemExit(f"repeating demos needs at least 2 repeats, not {times}")
    source, keys, episodes = read_episodes(demos)
    write_episodes(out, source, keys, (e for _ in range(times) for e in episodes))

"""Read a state dataset of demos as numpy episodes, and write edited episodes to a new dataset safely.

`moved_demos` (and the benchmarks' copy scripts) change what the episodes hold, not how a LeRobotDataset is
read or written: this module is that shared part.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable
from pathlib import Path

import datasets
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_env_panda.panda_env import CONTROL_HZ
from lerobot_env_panda.record import ROBOT_TYPE


def read_episodes(demos: Path) -> tuple[LeRobotDataset, list[str], list[dict[str, np.ndarray]]]:
    """The dataset, its float32 feature keys and one {key: (frames, dims) array} per episode.

    Raises ``ValueError`` for a root that is not a dataset (LeRobot would otherwise look for it on the Hub)
    and for a dataset of several tasks (the edited episodes are written under its one task).
    """
    if not (Path(demos) / "meta" / "info.json").is_file():
        raise ValueError(f"{demos} is not a LeRobotDataset root (no meta/info.json)")
    source = LeRobotDataset("local/demos", root=demos)
    if len(source.meta.tasks) != 1:
        raise ValueError(f"{demos} holds {len(source.meta.tasks)} tasks: the copies need demos of one")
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

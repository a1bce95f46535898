"""How the recorder adds an episode so that a kill at any instant leaves a loadable dataset.

LeRobot (v3) writes parquet footers only in ``finalize()``, encodes videos for up to a second
after opening the episode's data file, and rewrites ``meta/info.json`` in place, so a dataset it
is writing to cannot be read. The recorder therefore never lets LeRobot write into the root:

1. :func:`stage` mirrors ``<root>/meta`` into ``<root>/.panda_recorder_staging``; the episode is
   written there by a ``LeRobotDataset.resume`` of that mirror and finalized.
2. :func:`publish` moves the episode's new data and video files into the root and replaces the
   root's metadata files with the mirror's, each by a rename. Every state in between loads
   consistently but one: after the ``meta/episodes`` rename and before the last one, of
   ``info.json``, the episode list holds the new episode and ``info.json`` not yet (~0.2 ms here).
3. :func:`commit` stores the episode count with copies of ``info.json`` and ``stats.json`` in
   ``meta/panda_recorder.json`` (replaced atomically).

A run killed in step 1 leaves only the mirror, rebuilt at the next start. One killed in step 2,
or between 2 and 3, leaves files of an uncommitted episode; :func:`repair` removes them and
restores the metadata from the commit record.

Resuming after every episode has two costs that would grow with the dataset, kept flat here:
every resume reads each ``meta/episodes`` file (~7 ms each, and each resume starts a new one),
so :func:`compact_episode_metadata` folds them into one; and HF ``datasets`` caches an arrow copy
of each file set it reads (62 MB over 200 episodes in ``~/.cache``), so
:func:`private_datasets_cache` keeps those copies in the staging mirror.
"""

from __future__ import annotations

import contextlib
import json
import logging
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import datasets
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from lerobot.datasets.utils import DEFAULT_EPISODES_PATH

logger = logging.getLogger(__name__)

STATE_FILE = "meta/panda_recorder.json"
STAGING_DIR = ".panda_recorder_staging"
INFO_FILE = "meta/info.json"
STATS_FILE = "meta/stats.json"
TASKS_FILE = "meta/tasks.parquet"
EPISODES_GLOB = "meta/episodes/*/*.parquet"
PUBLISHING_SUFFIX = ".publishing"


class UnrepairableRootError(Exception):
    """The files at the root contradict the commit record in a way no removal can fix."""


def read_state(root: Path) -> dict[str, Any]:
    path = root / STATE_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def write_json_atomically(path: Path, content: Any) -> None:
    # A rename is atomic, so a kill leaves either the old file or the new one, never a torn one.
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(content, indent=2))
    tmp.replace(path)


def stage(root: Path) -> Path:
    """A fresh mirror of the LeRobot metadata of ``root`` for LeRobot to write the next episodes in."""
    staging = root / STAGING_DIR
    if staging.exists():
        shutil.rmtree(staging)  # what a killed run was writing: never published, so not in the dataset
    shutil.copytree(root / "meta", staging / "meta", ignore=shutil.ignore_patterns(Path(STATE_FILE).name))
    return staging


def publish(root: Path, staging: Path) -> None:
    """Move the episode finalized in ``staging`` into ``root``, one rename per file."""
    compact_episode_metadata(staging)
    new_files = [
        path for folder in ("videos", "data") for path in sorted((staging / folder).rglob("*")) if path.is_file()
    ]
    # Task list and stats may run ahead of the episode list harmlessly; the episode list and
    # info.json disagree only between their two renames, the last two.
    meta_files = [staging / TASKS_FILE, staging / STATS_FILE, *sorted(staging.glob(EPISODES_GLOB))]
    copies = []
    for source in [path for path in meta_files if path.is_file()] + [staging / INFO_FILE]:
        target = root / source.relative_to(staging)
        copy = target.with_name(target.name + PUBLISHING_SUFFIX)
        copy.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, copy)
        copies.append((copy, target))
    # LeRobotDataset sizes itself from the metadata, so a data file that no episode row lists yet
    # only adds rows past its end, and videos are opened only through episode rows.
    for source in new_files:
        target = root / source.relative_to(staging)
        target.parent.mkdir(parents=True, exist_ok=True)
        source.replace(target)
    for copy, target in copies:
        copy.replace(target)
    for stale in set(root.glob(EPISODES_GLOB)) - {target for _, target in copies}:
        stale.unlink()  # only a root written before compaction existed has more than one


def commit(root: Path, state: dict[str, Any]) -> None:
    """Record the dataset published at ``root`` as committed, in ``state`` and on disk."""
    state["committed"] = _record_of_metadata(root)
    write_json_atomically(root / STATE_FILE, state)


def committed_record(root: Path, state: dict[str, Any]) -> dict[str, Any]:
    """The commit record; for a root written before records existed, what its metadata says."""
    return state["committed"] if "committed" in state else _record_of_metadata(root)


def compact_episode_metadata(root: Path) -> None:
    """Fold every ``meta/episodes`` file of the finalized dataset at ``root`` into the first one."""
    files = sorted(root.glob(EPISODES_GLOB))
    if len(files) < 2:
        return
    tables = [pq.read_table(path) for path in files]
    names = tables[0].schema.names
    merged = pa.concat_tables([table.select(names) for table in tables])
    for column in ("meta/episodes/chunk_index", "meta/episodes/file_index"):
        value = tables[0][column][0]
        merged = merged.set_column(names.index(column), column, pa.array([value.as_py()] * len(merged), value.type))
    pq.write_table(merged, files[0])
    for path in files[1:]:
        path.unlink()


@contextlib.contextmanager
def private_datasets_cache(staging: Path) -> Iterator[Path]:
    """Point HF ``datasets`` at a cache folder inside ``staging`` (so it goes with it) while recording."""
    folder = staging / "hf_datasets_cache"
    folder.mkdir()
    previous = datasets.config.HF_DATASETS_CACHE
    datasets.config.HF_DATASETS_CACHE = folder
    try:
        yield folder
    finally:
        datasets.config.HF_DATASETS_CACHE = previous


def repair(root: Path, record: dict[str, Any]) -> None:
    """Bring ``root`` back to the committed dataset of ``record`` (a no-op for an intact root).

    Raises ``UnrepairableRootError`` when a committed episode's files are missing or unreadable,
    or when ``meta/episodes`` does not list every committed episode.
    """
    n_committed, info = record["episodes"], record["info"]
    rows, trimmed = _committed_episode_rows(root, n_committed)
    referenced = _referenced_files(root, info, rows)
    for path in sorted(referenced):
        if not path.is_file() or (path.suffix == ".parquet" and not _readable(path)):
            raise UnrepairableRootError(f"committed file {path.relative_to(root)} is missing or unreadable")
    debris = [
        p for f in ("data", "videos") for p in sorted((root / f).rglob("*")) if p.is_file() and p not in referenced
    ]
    debris += sorted(root.glob(f"meta/**/*{PUBLISHING_SUFFIX}"))
    if n_committed == 0:
        debris += [path for path in (root / TASKS_FILE, root / STATS_FILE) if path.exists()]
    wanted = {INFO_FILE: info, STATS_FILE: record["stats"]}
    restore = [
        name for name, content in wanted.items() if content is not None and _json_or_none(root / name) != content
    ]
    for path, table in trimmed.items():
        pq.write_table(table, path.with_suffix(".tmp"))
        path.with_suffix(".tmp").replace(path)
    for path in debris:
        path.unlink()
    for name in restore:
        write_json_atomically(root / name, wanted[name])
    if debris or restore or trimmed:
        logger.warning(
            "%s: repaired what an interrupted publish left after the %d committed episodes: removed %s; "
            "dropped later rows from %s; restored %s from %s",
            root, n_committed, [str(p.relative_to(root)) for p in debris] or "nothing",
            [str(p.relative_to(root)) for p in trimmed] or "nothing", restore or "nothing", STATE_FILE,
        )  # fmt: skip


def _record_of_metadata(root: Path) -> dict[str, Any]:
    info = json.loads((root / INFO_FILE).read_text())
    stats_path = root / STATS_FILE
    stats = json.loads(stats_path.read_text()) if stats_path.is_file() else None
    return {"episodes": info["total_episodes"], "info": info, "stats": stats}


def _committed_episode_rows(root: Path, n_committed: int) -> tuple[list[dict[str, Any]], dict[Path, pa.Table]]:
    """Rows of ``meta/episodes`` for episodes ``< n_committed``, and the files to rewrite without later rows."""
    rows: list[dict[str, Any]] = []
    trimmed: dict[Path, pa.Table] = {}
    for path in sorted(root.glob(EPISODES_GLOB)):
        try:
            table = pq.read_table(path)
        except (pa.ArrowException, OSError) as e:
            raise UnrepairableRootError(
                f"{path.relative_to(root)} is unreadable ({e}); LeRobot writes a parquet footer only when "
                "it finalizes, so a recorder that did not finalize after every episode was killed"
            ) from e
        committed = table.filter(pc.less(table["episode_index"], n_committed))
        if len(committed) < len(table):
            trimmed[path] = committed
        rows += committed.select([name for name in table.schema.names if not name.startswith("stats/")]).to_pylist()
    found = sorted(row["episode_index"] for row in rows)
    if found != list(range(n_committed)):
        listed = f"episodes {found[0]}..{found[-1]} ({len(found)} rows)" if found else "no episode"
        raise UnrepairableRootError(f"meta/episodes lists {listed} but {n_committed} were committed")
    return rows, trimmed


def _referenced_files(root: Path, info: dict[str, Any], rows: list[dict[str, Any]]) -> set[Path]:
    video_keys = [key for key, ft in info["features"].items() if ft["dtype"] == "video"]
    files = set()
    for row in rows:
        files.add(root / info["data_path"].format(**_file_indices(row, "data")))
        files.add(root / DEFAULT_EPISODES_PATH.format(**_file_indices(row, "meta/episodes")))
        for key in video_keys:
            files.add(root / info["video_path"].format(video_key=key, **_file_indices(row, f"videos/{key}")))
    return files


def _file_indices(row: dict[str, Any], prefix: str) -> dict[str, int]:
    return {"chunk_index": row[f"{prefix}/chunk_index"], "file_index": row[f"{prefix}/file_index"]}


def _readable(path: Path) -> bool:
    try:
        pq.read_metadata(path)
    except (pa.ArrowException, OSError):
        return False
    return True


def _json_or_none(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None

"""The copy-making scripts' shared command line (`distractor_copies.py`, `placing_copies.py`, ...), and demos
repeated into one dataset. They read and write datasets through `lerobot_env_panda.episodes`.
"""

import argparse
from pathlib import Path

from lerobot.utils.import_utils import register_third_party_plugins

register_third_party_plugins()
from lerobot_env_panda.episodes import read_episodes, write_episodes  # noqa: E402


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


def repeat_demos(demos: Path, out: Path, times: int) -> None:
    """`demos` written `times` times over into one dataset at `out`: the same episodes sampled `times` as often
    beside data joined to them later (a recovery profile's episodes)."""
    if times < 2:
        raise SystemExit(f"repeating demos needs at least 2 repeats, not {times}")
    source, keys, episodes = read_episodes(demos)
    write_episodes(out, source, keys, (e for _ in range(times) for e in episodes))

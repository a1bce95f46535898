"""RingInsertion demos plus copies of each with the distractors redrawn: the expert's labels, other layouts.

Both policies read the green and blue rings and stands as much as the red ones (`input_sensitivity.py`),
and a ring turned in a layout the 30 demos show rarely is missed ("Where the pick fails" in
benchmarks/README.md), while the scripted expert never reads the distractors: its actions are a function
of the red ring, the red stand and the arm alone (`tests/benchmarks/test_distractor_copies.py` checks
that on a rolled-out layout). So an episode with the distractors laid out elsewhere is as true a demo as
the recorded one, and it tells the network that they do not matter. Each copy keeps every frame's joint
state, action and red-object entries and redraws the green and blue rings (and stands) the way the task
lays them out (`RingInsertion.randomize`): the two slots of their row the red one leaves free, in random
order, each jittered by up to `JITTER` in x and y; a distractor's own motion over the episode (a nudge
by the arm) is kept as an offset from its new place.

    python benchmarks/distractor_copies.py --demos <30-demo root> --out <root> --copies 4
"""

from pathlib import Path

import numpy as np
from demo_copies import copies_parser, parse_copies_args
from lerobot.utils.constants import OBS_ENV_STATE
from lerobot_env_panda.episodes import read_episodes, write_episodes
from lerobot_env_panda.tasks.ring_insertion import (
    JITTER,
    RING_ROW_Y,
    RING_SLOTS_X,
    STAND_ROW_Y,
    RingInsertion,
)
from tqdm import tqdm

# row -> (red object's x column, the row's y, the two distractors' (x, y) columns: the task's distractor_groups)
ROWS = {
    kind: (list(RingInsertion.env_state_names).index(red), row_y, [pair.start for pair in group])
    for (red, row_y, kind), group in zip(
        (("red_ring_pos_x", RING_ROW_Y, "ring"), ("red_stand_pos_x", STAND_ROW_Y, "stand")),
        RingInsertion.distractor_groups,
        strict=True,
    )
}


def redraw(env_state: np.ndarray, rng: np.random.Generator, rows: tuple[str, ...] = tuple(ROWS)) -> np.ndarray:
    """`env_state` (frames, dims) of one episode with the distractors of `rows` moved to a new layout of their row."""
    out = env_state.copy()
    for red_x, row_y, columns in (ROWS[row] for row in rows):
        red_slot = int(np.argmin(np.abs(np.asarray(RING_SLOTS_X) - env_state[0, red_x])))
        free = rng.permutation([s for s in range(len(RING_SLOTS_X)) if s != red_slot])
        for slot, x in zip(free, columns, strict=True):
            place = np.array([RING_SLOTS_X[slot], row_y]) + rng.uniform(-JITTER, JITTER, size=2)
            out[:, x : x + 2] = place + (env_state[:, x : x + 2] - env_state[0, x : x + 2])
    return out


def check_layout(names: list[str]) -> None:
    """The demos must list RingInsertion's environment_state by colour (the recorder's default)."""
    expected = list(RingInsertion.env_state_names)
    if names[: len(expected)] != expected:
        raise SystemExit(
            f"{OBS_ENV_STATE} is {names[: len(expected)]}, not RingInsertion's by-colour layout {expected}: "
            "only demos recorded without --sort-distractors can be copied"
        )


def write_copies(demos: Path, out: Path, copies: int, seed: int = 0, rows: tuple[str, ...] = tuple(ROWS)) -> dict:
    """Write the demos and `copies` copies of each with the distractors of `rows` redrawn (all of the first
    copy, then all of the next, ...) to `out`, through a `.partial` directory renamed into place when complete."""
    if copies < 1:
        raise SystemExit(f"--copies must be at least 1, not {copies}")
    if not rows or set(rows) - set(ROWS):
        raise SystemExit(f"--rows must name some of {list(ROWS)}, not {list(rows)}")
    source, keys, episodes = read_episodes(demos)
    check_layout(source.meta.features[OBS_ENV_STATE]["names"])
    rng = np.random.default_rng(seed)
    sets = tqdm(range(copies + 1), desc="demos, then copies", unit="set")
    write_episodes(
        out,
        source,
        keys,
        (
            episode if copy == 0 else {**episode, OBS_ENV_STATE: redraw(episode[OBS_ENV_STATE], rng, rows)}
            for copy in sets
            for episode in episodes
        ),
    )
    return {
        "episodes": len(episodes) * (copies + 1),
        "frames": sum(len(e[OBS_ENV_STATE]) for e in episodes) * (copies + 1),
    }


def main() -> None:
    parser = copies_parser(
        __doc__, "root of a RingInsertion state dataset", "redrawn copies of each demo, beside the demo itself"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the redrawn layouts")
    parser.add_argument("--rows", nargs="+", default=list(ROWS), help=f"the rows redrawn, of {list(ROWS)}")
    args = parse_copies_args(parser)
    print(write_copies(args.demos, args.out, args.copies, args.seed, tuple(args.rows)))


if __name__ == "__main__":
    main()

"""How far off the red peg's axis the demos carry the red ring on its way down (RingInsertion-v0).

For each demo: the ring's horizontal offset from the peg's axis when its bottom first comes down to each
height of HEIGHTS_MM above the peg's top, counting only frames with the ring within NEAR_MM of the axis
(so a ring still crossing the table is not read as a descent). It is the demos' side of the held paths
`ring_failures.py` draws: a policy that hovers further off than every demo at that height is outside what
the demos show. Needs demos recorded with the object offsets. Results in
`benchmarks/results/descent_offsets_<name>.{json,md}`.

    python benchmarks/descent_offsets.py --demos benchmarks/runs/cpu-4k-ring-relative/data/ringinsertion_v0 \
        --name ring_relative
"""

import argparse
import json
from pathlib import Path

import numpy as np
from lerobot.utils.constants import OBS_ENV_STATE
from lerobot_env_panda.episodes import read_episodes
from lerobot_env_panda.tasks.ring_insertion import RING_HALF_HEIGHT

HERE = Path(__file__).parent
HEIGHTS_MM = (80, 60, 40, 20, 10, 0)  # ring bottom above the peg top; the expert carries it at ~90
NEAR_MM = 30.0
OFFSET = "red_ring_from_peg_top_"


def descent_offsets(env_state: np.ndarray, names: list[str]) -> dict[int, float]:
    """{height mm: the ring's offset from the axis (mm) on the first frame its bottom is that low near the
    axis} for one episode's (frames, dims) `environment_state`; heights it never reaches are left out."""
    if f"{OFFSET}x" not in names:
        raise SystemExit(f"the demos' environment_state has no {OFFSET}x: record them with --object-offsets")
    x = names.index(f"{OFFSET}x")
    horizontal = 1000 * np.linalg.norm(env_state[:, x : x + 2], axis=1)
    bottom = 1000 * (env_state[:, x + 2] - RING_HALF_HEIGHT)
    near = horizontal < NEAR_MM
    out = {}
    for height in HEIGHTS_MM:
        frames = np.flatnonzero(near & (bottom <= height))
        if len(frames):
            out[height] = float(horizontal[frames[0]])
    return out


def summary(per_episode: list[dict[int, float]]) -> dict[int, dict[str, float]]:
    """Median and largest offset over the episodes, per height."""
    out = {}
    for height in HEIGHTS_MM:
        values = [e[height] for e in per_episode if height in e]
        if values:
            out[height] = {"episodes": len(values), "median_mm": float(np.median(values)), "max_mm": max(values)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=Path, required=True, help="a RingInsertion-v0 state dataset with offsets")
    parser.add_argument("--name", required=True, help="suffix of the results files")
    args = parser.parse_args()
    source, _, episodes = read_episodes(args.demos)
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    table = summary([descent_offsets(e[OBS_ENV_STATE], names) for e in episodes])
    out = HERE / "results" / f"descent_offsets_{args.name}"
    out.with_suffix(".json").write_text(json.dumps({"demos": len(episodes), "by_height_mm": table}, indent=1))
    lines = [
        f"# The demos' ring offset from the peg's axis on the way down ({len(episodes)} demos)",
        "",
        "| ring bottom above the peg top, mm | demos | offset from the axis, mm median | max |",
        "|---|---|---|---|",
        *(f"| {h} | {r['episodes']} | {r['median_mm']:.1f} | {r['max_mm']:.1f} |" for h, r in table.items()),
    ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

"""Demo layouts of RingInsertion-v0 spread over the layouts the policy must handle (greedy k-medoids).

`pick_coverage.py` found the rings not picked where the 30 demo layouts leave gaps, and a consecutive
seed range chosen to fill one gap (`cpu-4k-ring-corner`) opened others. This picks the 30 demo seeds
from a pool of candidate seeds greedily (facility location: each next seed is the candidate that most
lowers the mean distance from the pool's layouts to their nearest demo), so a layout drawn as the
evaluation draws them lies as near a demo as 30 seeds allow, to the greedy's approximation. (A
farthest-point choice, which bounds the largest gap instead, picks the extremes and left the median
gap to the evaluation layouts above that of seeds 0-29: 1.46 against 1.36.) A layout is the poses the expert acts on:
the red ring's x, y and yaw and the red stand's x, y, each scaled by its jitter (positions by
`JITTER`, the yaw by its half-range), so the 12 cm between slots counts 8 units and the 9 slot pairs
are covered before any is covered twice. The distractors are left out: the expert ignores them and
sorting them by position did not change success (benchmarks/README, "sort_distractors").

    python benchmarks/spread_demos.py [--n 30] [--candidates 3000]

prints the seeds (profile `cpu-4k-ring-spread` lists them; a test checks they are reproduced) and, for
each demo set of the RingInsertion profiles, the distance from the 50 evaluation layouts to their
nearest demo. Results in `results/spread_demos.{json,md}`.
"""

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
from lerobot_env_panda.tasks.ring_insertion import JITTER, RING_SEGMENTS

TASK = "RingInsertion-v0"
EVAL_SEED, EVAL_EPISODES = 100_000, 50
SCALE = np.array([JITTER, JITTER, np.pi / RING_SEGMENTS, JITTER, JITTER])  # ring x, y, yaw; stand x, y


def features(seeds) -> np.ndarray:
    """(len(seeds), 5): each seed's red ring x, y, yaw and red stand x, y, in jitter units."""
    env = gym.make(f"lerobot_env_panda/{TASK}", obs_type="state")
    rows = [env.reset(seed=int(s))[0]["environment_state"][:6] for s in seeds]
    env.close()
    poses = np.array(rows, dtype=np.float64)[:, [0, 1, 3, 4, 5]]  # drop the ring's height
    return poses / SCALE


def greedy_medoids(points: np.ndarray, n: int) -> list[int]:
    """Indices of `n` rows chosen greedily, each the one that most lowers the mean distance to the nearest chosen."""
    squared = (points**2).sum(1)
    distances = np.sqrt(np.maximum(squared[:, None] + squared[None] - 2 * points @ points.T, 0))  # (candidate, point)
    nearest, chosen = np.full(len(points), np.inf), []
    for _ in range(n):
        mean_after = np.minimum(distances, nearest).mean(1)
        mean_after[chosen] = np.inf
        chosen.append(int(np.argmin(mean_after)))
        nearest = np.minimum(nearest, distances[chosen[-1]])
    return chosen


def spread_seeds(n: int = 30, candidates: int = 3000) -> tuple[int, ...]:
    """`n` demo seeds from 0 .. `candidates` - 1 (far from the evaluation seeds), sorted."""
    chosen = greedy_medoids(features(range(candidates)), n)
    return tuple(sorted(chosen))  # candidate i is seed i


def nearest_demo(demo_seeds, points: np.ndarray) -> np.ndarray:
    """Distance (jitter units) from each row of `points` (layout features) to its nearest demo layout."""
    return np.linalg.norm(points[:, None] - features(demo_seeds)[None], axis=2).min(1)


def gaps(demo_seeds, eval_points: np.ndarray) -> dict:
    """Distance (jitter units) from the evaluation layouts to their nearest demo layout: median, p90, max."""
    nearest = nearest_demo(demo_seeds, eval_points)
    quantiles = np.percentile(nearest, [50, 90, 100])
    return {k: round(float(v), 2) for k, v in zip(("median", "p90", "max"), quantiles, strict=True)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=30, help="demo seeds to choose")
    parser.add_argument("--candidates", type=int, default=3000, help="choose among seeds 0 .. candidates - 1")
    args = parser.parse_args()
    seeds = spread_seeds(args.n, args.candidates)
    eval_points = features(range(EVAL_SEED, EVAL_SEED + EVAL_EPISODES))
    sets = {
        "seeds 0-29": range(30),
        "seeds 1171-1200 (cpu-4k-ring-corner)": range(1171, 1201),
        "seeds 0-99 (cpu-100demos-ring)": range(100),
        "spread": seeds,
    }
    result = {"seeds": list(seeds), "gaps": {name: gaps(s, eval_points) for name, s in sets.items()}}
    out = Path(__file__).resolve().parent / "results" / "spread_demos"
    out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    lines = [
        f"# {TASK}: distance from the {EVAL_EPISODES} evaluation layouts to the nearest demo layout",
        "",
        "Units: the objects' jitter (1.5 cm for positions, 15 deg for the ring's yaw); red ring x, y, yaw and red",
        "stand x, y. `python benchmarks/spread_demos.py`.",
        "",
        "| demo set | median | p90 | max |",
        "|---|---|---|---|",
        *(f"| {name} | {g['median']} | {g['p90']} | {g['max']} |" for name, g in result["gaps"].items()),
        "",
        f"Spread seeds: {', '.join(map(str, seeds))}",
    ]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

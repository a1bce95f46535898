"""Demos plus retry segments: the expert sets RingInsertion's ring on the peg's top off the axis, then lifts it
clear, re-centres it and inserts it; each such episode joins the demos from the lift off the peg's top on.

Where the ring is not inserted, it is mostly set on the peg's top: it came down 8-12 mm off the axis, past the
4.5 mm clearance, and was let go there ("Where the offset arises" in benchmarks/README.md). The demos never show
that state, so nothing tells a policy what to do in it. Here the
expert (the grasp-miss one, so the ring sits in the hand in the places a policy's does) carries the ring over
the peg as usual, lowers it onto the top `--offset-mm` off the axis (uniform in that range, in a random
direction), presses it there and holds; then it plays its own phases from `lower` on: lift to just above the
peg, re-centred from where the ring really sits in the hand, insert, let go. Only the frames from that lift on
are kept (the deliberate miss is not a label), and only episodes where the ring did sit on the top and was
then inserted. Measured ("Retry segments" in benchmarks/README.md): neither QIL nor ACT learns the lift from
81 such segments; both hold a ring on the top instead of letting it go, with or without `--unstick-mm`.

    python benchmarks/retry_segments.py --demos <training data root> --out <root> [--retries 3]

`--retries-in FILE ...` only counts, in ring_failures.py's results files, the episodes whose held ring sat on the
peg's top and was then lifted clear of it: whether a policy retries.
"""

import argparse
import collections
import json
from pathlib import Path

import numpy as np
from lerobot.utils.constants import ACTION, OBS_ENV_STATE
from lerobot.utils.import_utils import register_third_party_plugins
from lerobot_env_panda.episodes import read_episodes, write_episodes
from tqdm import tqdm

register_third_party_plugins()
from lerobot_env_panda.experts.base import Phase, Pose, WaypointExpert, hold, phases_from  # noqa: E402
from lerobot_env_panda.experts.ring_insertion import NEAR_RING_Z, ring_insertion_phases  # noqa: E402
from lerobot_env_panda.panda_env import PandaEnv  # noqa: E402
from lerobot_env_panda.record import GRASP_MISSES_STREAM, to_frame  # noqa: E402
from lerobot_env_panda.tasks import TASKS  # noqa: E402
from lerobot_env_panda.tasks.ring_insertion import PEG_TOP, RING_HALF_HEIGHT  # noqa: E402
from measure import OFFSET_OPTIONS  # noqa: E402
from ring_failures import CLEARANCE_MM, NEAR_PEG_MM  # noqa: E402

TASK = "RingInsertion-v0"
RETRY_STREAM = 3  # the offsets' generator: SeedSequence([seed, 3, retry]), apart from the layout's and the pinch's
PRESS_Z = PEG_TOP + RING_HALF_HEIGHT - 0.008  # ring centre this low: the hand presses 8 mm into the top
STUCK_BOTTOM = -0.002  # m: the ring's bottom at least this high over the peg top after the press: it sat on the top
OFFSET_MM = (6.0, 14.0)  # the range of the offsets from the axis the ring is set down at (the stuck rings': ~10)
MAX_STEPS = 400
UNSTICK_STEPS = 4  # the quick lift's control steps: the hand moves up from the first labelled frame on
ON_TOP_MM, LIFTED_MM = 2.0, 5.0  # a policy's retry in ring_failures' held paths: on the top, then this far clear


def _beside_peg(ring_z: float, offset: np.ndarray):
    """Target putting the ring centre `offset` (m, horizontal) off the peg's axis, at height `ring_z`."""

    def target(state: dict[str, np.ndarray], start: Pose) -> Pose:
        in_hand = state["ring_pos"] - state["grip_pos"]
        return Pose(np.array([*(state["peg_pos"][:2] + offset - in_hand[:2]), ring_z - in_hand[2]]), start.yaw)

    return target


def retry_phases(offset: np.ndarray, unstick_mm: float = 0.0) -> tuple[list[Phase], str]:
    """The expert's phases with the ring set down `offset` off the axis before `lower`, and the first phase of
    the retry: `lower` itself, or with `unstick_mm` a quick lift of the hand that far (UNSTICK_STEPS) before it."""
    phases = ring_insertion_phases()
    names = [phase.name for phase in phases]
    miss = [
        Phase("lower_beside", 14, _beside_peg(NEAR_RING_Z, offset), gripper=0.0),
        Phase("press", 10, _beside_peg(PRESS_Z, offset), gripper=0.0),
        Phase("stuck", 6, hold, gripper=0.0),
    ]
    retry = phases_from(phases, "lower")
    if unstick_mm:
        retry = [Phase("unstick", UNSTICK_STEPS, lambda state, start: start.moved(dz=unstick_mm / 1000), 0.0), *retry]
    return phases[: names.index("lower")] + miss + retry, retry[0].name


def retry_episode(
    env: PandaEnv, seed: int, retry: int, offset_mm: tuple[float, float], unstick_mm: float = 0.0
) -> dict:
    """Retry `retry` on layout `seed`: its frames from the retry on, if the ring sat on the top and went in."""
    rng = np.random.default_rng([seed, RETRY_STREAM, retry])
    radius, angle = rng.uniform(*offset_mm) / 1000, rng.uniform(0, 2 * np.pi)
    obs, _ = env.reset(seed=seed)
    phases, first_retry = retry_phases(radius * np.array([np.cos(angle), np.sin(angle)]), unstick_mm)
    expert = WaypointExpert(env, phases, grasp_misses=np.random.default_rng([seed, GRASP_MISSES_STREAM, retry]))
    frames, start, on_top, success = [], None, False, False
    for _ in range(MAX_STEPS):
        action = expert(obs)
        if start is None and expert.phase == first_retry:
            start = len(frames)
        frames.append(to_frame(obs, action, env.task_description))
        obs, _, success, _, _ = env.step(action)
        if expert.phase == "stuck":  # where the ring's bottom is at the hold's last step decides
            on_top = env.privileged_state()["ring_pos"][2] - RING_HALF_HEIGHT - PEG_TOP >= STUCK_BOTTOM
        if success:
            break
    kept = bool(success and on_top and start is not None)
    return {"seed": seed, "retry": retry, "offset_mm": round(1000 * radius, 2), "on_top": bool(on_top),
            "success": bool(success), "frames": frames[start:] if kept else []}  # fmt: skip


def write_retry_segments(
    demos: Path, out: Path, seeds: list[int], retries: int, offset_mm: tuple[float, float], unstick_mm: float = 0.0
) -> dict:
    """Write the episodes of `demos`, then the kept retry segments on layouts `seeds` (`retries` each), to `out`
    (through `.partial`); an existing `out` is refused before any rollout."""
    if out.exists():
        raise SystemExit(f"{out} exists: not overwritten")
    source, keys, episodes = read_episodes(demos)
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    options = next((o for o in OFFSET_OPTIONS if list(TASKS[TASK].state_names(**o)) == names), None)
    if options is None:
        raise SystemExit(f"{demos} is not RingInsertion state data listed by colour: its segments would not fit")
    env = PandaEnv(TASK, obs_type="state", render_mode=None, **options)
    layouts = tqdm(seeds, desc="retry episodes", unit="layout")
    runs = [retry_episode(env, seed, r, offset_mm, unstick_mm) for seed in layouts for r in range(retries)]
    kept = [run["frames"] for run in runs if run["frames"]]
    if not kept:
        raise SystemExit("no retry episode was kept: the expert never set the ring on the top and then inserted it")
    segments = [{k: np.stack([frame[k] for frame in frames]) for k in keys} for frames in kept]
    write_episodes(out, source, keys, tqdm([*episodes, *segments], desc="demos, then retry segments", unit="ep"))
    return {
        "episodes": len(episodes) + len(segments),
        "attempts": len(runs),
        "on_top": sum(run["on_top"] for run in runs),
        "kept": len(kept),
        "segment_frames_mean": float(np.mean([len(s[ACTION]) for s in segments])),
        "demo_frames": sum(len(e[ACTION]) for e in episodes),
    }


def lifted_off_top(episode: dict) -> bool:
    """Whether a ring_failures episode's held ring sat on the peg's top (past the clearance, its bottom within
    ON_TOP_MM of the top) and was lifted LIFTED_MM clear of it afterwards, still held: a retry."""
    path = np.array(episode["held_path"]).reshape(-1, 2)  # (offset from the axis, bottom over the top), mm
    offset, above = path.T
    on_top = np.flatnonzero((offset > CLEARANCE_MM) & (offset <= NEAR_PEG_MM) & (np.abs(above) <= ON_TOP_MM))
    return bool(len(on_top)) and bool((above[on_top[0] :] >= LIFTED_MM).any())


def retries_in(results: Path) -> dict[str, dict[str, int]]:
    """Per layout group of a ring_failures results file: episodes by outcome, and of those how many retried."""
    try:
        groups = json.loads(results.read_text())["episodes"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise SystemExit(f"{results} is not a ring_failures.py results file ({error!r})") from error
    return {
        group: {
            **collections.Counter(e["outcome"] for e in episodes),
            **{
                f"{o}, retried": n
                for o, n in collections.Counter(e["outcome"] for e in episodes if lifted_off_top(e)).items()
            },
        }
        for group, episodes in groups.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=Path, help="root of the training data the segments join")
    parser.add_argument("--out", type=Path, help="root to write (must not exist)")
    parser.add_argument("--seeds", type=int, nargs=2, default=(0, 30), metavar=("START", "COUNT"), help="layouts")
    parser.add_argument("--retries", type=int, default=3, help="episodes per layout, each its own offset and pinch")
    parser.add_argument(
        "--offset-mm", type=float, nargs=2, default=OFFSET_MM, metavar=("MIN", "MAX"), help="off the axis, uniform"
    )
    parser.add_argument("--unstick-mm", type=float, default=0.0, help="a quick lift this high begins the retry")
    parser.add_argument("--retries-in", type=Path, nargs="+", metavar="FILE", help="only count retries in these")
    args = parser.parse_args()
    if args.retries_in:
        for results in args.retries_in:
            print(results.name, json.dumps(retries_in(results)))
        return
    if not (args.demos and args.out):
        parser.error("--demos and --out are required unless --retries-in")
    start, count = args.seeds
    print(
        write_retry_segments(
            args.demos, args.out, list(range(start, start + count)), args.retries, args.offset_mm, args.unstick_mm
        )
    )


if __name__ == "__main__":
    main()

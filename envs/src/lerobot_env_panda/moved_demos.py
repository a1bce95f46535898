"""``lerobot-panda-move-demos``: a state dataset of demos plus copies of each moved to new layouts.

    lerobot-panda-move-demos --demos <root of 30 demos> --out <new root> [--copies 4] [--seed 0] [--verify]
        [--push-to-hub --repo-id <user/name>]

Policies trained on 30 demos pick and place well where the 30 layouts are dense and miss where they leave
gaps: on StackCubes a cube set down 1-3 cm off the green one on a new layout, on RingInsertion a ring turned
or placed where few demos were. A scripted expert's motion is a function of where the object it picks and
the goal it places it on lie (RingInsertion's expert ignores the distractors), and its phases last the same
number of steps on every layout, so a demo can be moved to another layout of those two objects.

A copy draws a new place and yaw for the picked object and a new place (StackCubes: and yaw) for the goal the
way the task lays them out (`LAYOUTS`: RingInsertion's red ring and red stand in the slots they have in the
demo, jittered by up to `JITTER`, the ring's yaw within the 12-gon's +-15 deg; StackCubes' red and green
cubes anywhere in their 14 x 14 cm squares, yaws within +-15 deg) and moves every frame's grip pose, the
recorded joints and the joint targets alike (forward kinematics), by a blend of the two moves: none at the
arm's start, growing to the picked object's move as the hand reaches it, then from that to the goal's as it
carries the object over (by the pose's own progress along the way). The hand turns with the picked object's
yaw as it reaches it, and while carrying to the goal's yaw where the expert aligns the object with it
(StackCubes); the ring keeps its turn. The moved poses are solved back to joints by the arm's IK (`ArmIK`,
pulled towards the recorded joints, so the posture changes least). The picked object's `environment_state`
entries move by their own progress the same way, the goal's by its move; the object offsets
(`--object-offsets`) are recomputed from the moved poses. The arm's lag behind its targets is kept as
recorded rather than simulated, so a copy approximates the demo the expert would record on that layout: the
joint targets put the hand within about 1 mm of the expert's own there (the benchmarks' `warp_check.py`).
`--verify` plays each copy's joint targets open loop in the simulator on its layout (`moved_layouts`) and
redraws the layouts where they do not do the task: without it, 6% of RingInsertion's copies and none of
StackCubes' fail there (the benchmarks' `replay_check.py`).

Only StackCubes and RingInsertion state demos (`--obs-type state`, RingInsertion's listed by colour, without
`--fine-offsets`) can be moved; BoxLid has no picked object to move. The output is written through a
``.partial`` directory renamed into place when complete, so an interrupted run leaves no half dataset, and an
existing ``--out`` is refused untouched.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from tqdm import tqdm

from lerobot_env_panda.episodes import read_episodes, write_episodes
from lerobot_env_panda.kinematics import ArmIK
from lerobot_env_panda.moved_layouts import layout_seeds, plays_out
from lerobot_env_panda.panda_env import HOME_QPOS
from lerobot_env_panda.tasks import stack_cubes
from lerobot_env_panda.tasks.ring_insertion import (
    JITTER,
    RING_ROW_Y,
    RING_SEGMENTS,
    RING_SLOTS_X,
    STAND_ROW_Y,
    RingInsertion,
)

CLOSED = 0.5  # a gripper command (0 closed, 1 open) below this closes the fingers: where the carry starts

IK_TOLERANCE = 1e-3  # m: a moved pose the arm cannot reach closer than this makes the layout redrawn
DRAWS = 20  # layouts tried per copy before giving up on a demo

Places = Callable[[np.ndarray, np.ndarray, np.random.Generator], tuple[np.ndarray, np.ndarray]]


def _ring_places(ring: np.ndarray, stand: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """New places of the red ring and stand (x, y), jittered in the slots they have in the demo."""
    slots = np.asarray(RING_SLOTS_X)
    new = [
        np.array([slots[np.argmin(np.abs(slots - xy[0]))], row]) + rng.uniform(-JITTER, JITTER, 2)
        for xy, row in ((ring, RING_ROW_Y), (stand, STAND_ROW_Y))
    ]
    return tuple(new)


def _cube_places(red: np.ndarray, green: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """New places of the red and green cubes (x, y), anywhere in their squares as the task draws them."""
    return tuple(
        np.array([rng.uniform(*xs), rng.uniform(*ys)]) for xs, ys in (stack_cubes.PICK_REGION, stack_cubes.BASE_REGION)
    )


@dataclass(frozen=True)
class Layout:
    """How one task's demos are moved: which `environment_state` entries name the picked object and its goal."""

    task: str
    pick: str  # the picked object's prefix in environment_state ("<pick>_pos_x", "<pick>_yaw", "<pick>_from_grip_x")
    goal: str  # the goal's prefix ("<goal>_pos_x"; "<goal>_yaw" where `goal_turns`)
    from_goal: str  # the prefix of the picked object's offset from its goal ("<from_goal>_x")
    period: float  # rad: the objects look the same after this turn (yaws are observed modulo it)
    max_yaw: float  # rad: the task's yaws are uniform in +- this
    places: Places  # (demo pick xy, demo goal xy, rng) -> their new places, drawn as the task draws them
    goal_turns: bool  # the goal has a yaw, and the expert turns the carried object to it


LAYOUTS = {
    layout.task: layout
    for layout in (
        Layout(
            task="RingInsertion-v0",
            pick="red_ring",
            goal="red_stand",
            from_goal="red_ring_from_peg_top",
            period=2 * np.pi / RING_SEGMENTS,
            max_yaw=np.pi / RING_SEGMENTS,
            places=_ring_places,
            goal_turns=False,
        ),
        Layout(
            task="StackCubes-v0",
            pick="red_cube",
            goal="green_cube",
            from_goal="red_cube_from_stacked",
            period=np.pi / 2,
            max_yaw=stack_cubes.MAX_YAW,
            places=_cube_places,
            goal_turns=True,
        ),
    )
}


def layout_of(names: list[str]) -> Layout:
    """The task whose demos list `environment_state` as `names` (RingInsertion's by colour)."""
    for task in (RingInsertion, stack_cubes.StackCubes):
        expected = list(task.env_state_names)
        if names[: len(expected)] == expected:
            return LAYOUTS[f"{task.__name__}-v0"]
    if "red_ring_pos_x" in names:
        raise ValueError(
            f"{OBS_ENV_STATE} {names} lists RingInsertion's distractors by position: only demos recorded "
            "without --sort-distractors can be moved"
        )
    raise ValueError(f"{OBS_ENV_STATE} {names} is neither RingInsertion's nor StackCubes': only those can be moved")


@dataclass(frozen=True)
class Move:
    """A new layout as moves from a demo's: the picked object's place (x, y, m) and yaw (rad), the goal's place,
    and the goal's yaw (None where it has none: the hand keeps the picked object's turn while carrying)."""

    pick: np.ndarray
    yaw: float
    goal: np.ndarray
    goal_yaw: float | None = None

    @property
    def end_yaw(self) -> float:
        """The turn the hand has once the object is over its goal."""
        return self.yaw if self.goal_yaw is None else self.goal_yaw


def draw_move(env_state: np.ndarray, names: list[str], rng: np.random.Generator) -> Move:
    """A layout of the picked object and its goal drawn as the task draws them."""
    layout = layout_of(names)
    pick, goal = (env_state[0, names.index(f"{obj}_pos_x") :][:2] for obj in (layout.pick, layout.goal))
    new_pick, new_goal = layout.places(pick, goal, rng)

    def turn(obj: str) -> float:
        return float(rng.uniform(-layout.max_yaw, layout.max_yaw) - env_state[0, names.index(f"{obj}_yaw")])

    yaw = turn(layout.pick)  # drawn before the goal's: the ring's layouts stay those drawn before
    return Move(new_pick - pick, yaw, new_goal - goal, turn(layout.goal) if layout.goal_turns else None)


def wrap(yaw: np.ndarray, period: float) -> np.ndarray:
    """`yaw` in [-period / 2, period / 2), as symmetric objects' yaws are observed."""
    return (yaw + period / 2) % period - period / 2


def progress(xy: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """How far along from `start` to `end` (2,) each point of `xy` (frames, 2) is, projected and clipped to [0, 1]."""
    way = end - start
    return np.clip((xy - start) @ way / (way @ way), 0.0, 1.0)


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Warp:
    """Moves one demo's frames to a new layout (`Move`) through the arm's forward kinematics and IK."""

    def __init__(self, names: list[str]) -> None:
        self.layout = layout_of(names)
        env = gym.make(f"lerobot_env_panda/{self.layout.task}", obs_type="state")
        self.ik = ArmIK(env.unwrapped.model, rest_qpos=HOME_QPOS)
        env.close()
        self.names = names

    def joints(self, q: np.ndarray, closed_from: int, pick: np.ndarray, goal: np.ndarray, move: Move):
        """`q` (frames, 7) moved: each pose by its reach (before `closed_from`) or carry progress. Returns the new
        joints, the grip site's old and new positions (frames, 3) and the worst IK miss (m)."""
        poses = [self.ik.site_pose(qi) for qi in q]
        pos = np.array([p for p, _ in poses])
        reach = np.maximum.accumulate(
            1 - np.clip(np.linalg.norm(pos[:, :2] - pick, axis=1) / np.linalg.norm(pos[0, :2] - pick), 0, 1)
        )
        reach[closed_from:] = 1.0
        carry = progress(pos[:, :2], pick, goal)
        carry[:closed_from] = 0.0
        shift = reach[:, None] * ((1 - carry)[:, None] * move.pick + carry[:, None] * move.goal)
        turn = reach * ((1 - carry) * move.yaw + carry * move.end_yaw)
        moved, new_pos, miss = np.empty_like(q), np.empty_like(pos), 0.0
        for i, (qi, (p, rot)) in enumerate(zip(q, poses, strict=True)):
            target = p + [*shift[i], 0.0]
            self.ik.rest = qi  # the null-space pull keeps the recorded posture, not the expert's home one
            moved[i] = self.ik.solve(qi, target, _rz(turn[i]) @ rot, iters=30, tol=1e-5)
            new_pos[i] = self.ik.site_pose(moved[i])[0]
            miss = max(miss, float(np.linalg.norm(new_pos[i] - target)))
        return moved, pos, new_pos, miss

    def __call__(self, episode: dict[str, np.ndarray], move: Move) -> tuple[dict[str, np.ndarray], float]:
        """The episode moved to the layout `move` describes, and the worst IK miss (m) of its poses."""
        n, layout, env_state = self.names, self.layout, episode[OBS_ENV_STATE].astype(float)
        p, g = n.index(f"{layout.pick}_pos_x"), n.index(f"{layout.goal}_pos_x")
        pick0, goal = env_state[0, p : p + 2].copy(), env_state[0, g : g + 2].copy()
        closed = np.flatnonzero(episode[ACTION][:, 7] < CLOSED)
        if not len(closed):
            raise ValueError(f"an episode never closes the gripper: not a finished {layout.task} demo")
        state, action = episode[OBS_STATE].astype(float), episode[ACTION].astype(float)
        state[:, :7], grip, new_grip, miss_s = self.joints(state[:, :7], closed[0], pick0, goal, move)
        action[:, :7], _, _, miss_a = self.joints(action[:, :7], closed[0], pick0, goal, move)

        out = env_state.copy()
        carry = progress(env_state[:, p : p + 2], pick0, goal)
        pick_shift = (1 - carry)[:, None] * move.pick + carry[:, None] * move.goal
        out[:, p : p + 2] += pick_shift
        y = n.index(f"{layout.pick}_yaw")
        out[:, y] = wrap(env_state[:, y] + (1 - carry) * move.yaw + carry * move.end_yaw, layout.period)
        out[:, g : g + 2] += move.goal
        if move.goal_yaw is not None:
            gy = n.index(f"{layout.goal}_yaw")
            out[:, gy] = wrap(env_state[:, gy] + move.goal_yaw, layout.period)
        if f"{layout.pick}_from_grip_x" in n:  # the offsets, from the moved object, grip site and goal
            fg, fo = n.index(f"{layout.pick}_from_grip_x"), n.index(f"{layout.from_goal}_x")
            out[:, fg : fg + 3] += np.c_[pick_shift, np.zeros(len(out))] - (new_grip - grip)
            out[:, fo : fo + 2] += pick_shift - move.goal
        dtype = episode[OBS_STATE].dtype
        return {
            **episode,
            OBS_STATE: state.astype(dtype),
            ACTION: action.astype(dtype),
            OBS_ENV_STATE: out.astype(dtype),
        }, max(miss_s, miss_a)


def write_moved_copies(demos: Path, out: Path, copies: int, seed: int = 0, verify: bool = False) -> dict:
    """Write the demos and `copies` moved copies of each (all of the first copy, then all of the next, ...) to
    `out`, through a `.partial` directory renamed into place when complete. A layout whose moved poses the arm
    cannot reach within `IK_TOLERANCE` is redrawn, and if `verify`, one where the copy's joint targets, played
    open loop in the simulator, do not do the task."""
    if copies < 1:
        raise ValueError(f"--copies must be at least 1, not {copies}")
    source, keys, episodes = read_episodes(demos)
    if OBS_ENV_STATE not in source.meta.features or source.meta.video_keys:  # the copies would drop the videos
        raise ValueError(
            f"{demos} holds {sorted(source.meta.features)}: only state demos (`--obs-type state`, "
            f"{OBS_ENV_STATE} and no cameras) can be moved"
        )
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    task = layout_of(names).task
    if any(name.startswith("fine_") for name in names):
        raise ValueError(f"{demos} has fine offsets: only demos without --fine-offsets can be moved")
    failed, accept = [], None
    if verify:
        seeds = layout_seeds(demos, task, [e[OBS_ENV_STATE][0] for e in episodes])

        def accept(index: int, move: Move, copy: dict[str, np.ndarray]) -> bool:
            ok = plays_out(task, seeds[index], move, copy[ACTION], copy[OBS_ENV_STATE][0])
            if not ok:
                failed.append(index)
            return ok

    moved, redrawn, misses = [], 0, []
    for _, _, copy, miss, draws in moved_copies(episodes, names, copies, seed, accept):
        moved.append(copy)
        misses.append(miss)
        redrawn += draws - 1
    write_episodes(out, source, keys, [*episodes, *moved])
    report = {
        "episodes": len(episodes) + len(moved),
        "frames": sum(len(e[OBS_ENV_STATE]) for e in episodes) * (copies + 1),
        "layouts_redrawn": redrawn,
        "ik_miss_mm_max": 1000 * max(misses),
    }
    if verify:
        report["failed_in_simulator"] = {"layouts": len(failed), "of_demos": sorted(set(failed))}
    return report


def moved_copies(
    episodes: list[dict[str, np.ndarray]],
    names: list[str],
    copies: int,
    seed: int = 0,
    accept: Callable[[int, Move, dict[str, np.ndarray]], bool] | None = None,
) -> Iterator[tuple[int, Move, dict[str, np.ndarray], float, int]]:
    """Yield `copies` moved copies of each episode (all of the first copy, then all of the next, ...) as
    (episode index, move, copy, its IK miss in m, layouts drawn for it). A layout whose moved poses the arm
    cannot reach within `IK_TOLERANCE`, or whose copy `accept(index, move, copy)` refuses, is redrawn, so
    `seed` (and `accept`) alone fix every copy."""
    warp, rng = Warp(names), np.random.default_rng(seed)
    for _ in tqdm(range(copies), desc="moved copies", unit="set"):
        for index, episode in enumerate(episodes):
            for draws in range(1, DRAWS + 1):
                move = draw_move(episode[OBS_ENV_STATE], names, rng)
                copy, miss = warp(episode, move)
                if miss < IK_TOLERANCE and (accept is None or accept(index, move, copy)):
                    yield index, move, copy, miss, draws
                    break
            else:
                raise ValueError(
                    f"episode {index}: none of {DRAWS} layouts drawn is reachable within {IK_TOLERANCE} m"
                    + (" and plays out in the simulator" if accept else "")
                )


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=Path, required=True, help="root of a StackCubes or RingInsertion state dataset")
    parser.add_argument("--out", type=Path, required=True, help="root to write: the demos, then the copies")
    parser.add_argument("--copies", type=int, default=4, help="moved copies of each demo, beside the demo itself")
    parser.add_argument("--seed", type=int, default=0, help="seed of the drawn layouts")
    parser.add_argument(
        "--verify",
        action="store_true",
        help="play each copy's joint targets in the simulator on its layout; redraw the layouts where it fails",
    )
    parser.add_argument("--push-to-hub", action="store_true", help="push the written dataset to the Hub")
    parser.add_argument("--repo-id", help="the Hub dataset to push to, 'user/name' (needed by `--push-to-hub`)")
    args = parser.parse_args(argv)
    if args.out.exists():
        parser.error(f"`--out` {args.out} exists: not overwritten; choose a new directory")
    # Checked before the copies are made, so a bad id costs no minutes of IK.
    if args.push_to_hub and not re.fullmatch(r"[\w.-]+/[\w.-]+", args.repo_id or ""):
        parser.error(f"`--push-to-hub` needs `--repo-id` 'user/name', got {args.repo_id!r}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    try:
        report = write_moved_copies(args.demos, args.out, args.copies, args.seed, args.verify)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    print(json.dumps({"root": str(args.out), **report}, indent=2))
    if args.push_to_hub:
        LeRobotDataset(args.repo_id, root=args.out).push_to_hub()


if __name__ == "__main__":
    main()

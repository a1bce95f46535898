"""RingInsertion demos plus copies moved to other layouts of the red ring and stand, the expert's motion with them.

The policies pick where the 30 demo layouts are dense and miss where they leave gaps (a ring turned
clockwise, a corner of a slot), and aim 4-6 mm off over the peg on new layouts ("Where the pick fails",
"The fit is coarser than the clearance" in benchmarks/README.md). The scripted expert's motion is a function
of where the red ring and the red stand lie (it ignores the distractors, `distractor_copies.py`), and its
phases last the same number of steps on every layout, so a demo can be moved to another layout of the two.

A copy draws a new place and yaw for the red ring and a new place for the red stand the way the task lays
them out (`RingInsertion.randomize`: the same slots, jittered by up to `JITTER`, yaw within the 12-gon's
+-15 deg) and moves every frame's grip pose, the recorded joints and the joint targets alike (forward
kinematics), by a blend of the two moves: none at the arm's start, growing to the ring's move as the hand
reaches the ring, then from the ring's move to the stand's as it carries the ring over the peg (by the
pose's own progress along the way); the hand turns with the ring's yaw as it reaches it. The moved poses
are solved back to joints by the arm's IK (`ArmIK`, pulled towards the recorded joints, so the posture
changes least). The red ring's entries move by their own progress the same way, the red stand's by the
stand's move; the offsets are recomputed from the moved poses. The arm's lag behind its targets is kept
as recorded rather than simulated, so a copy approximates the demo the expert would record on that layout
(`tests/benchmarks/test_warp_copies.py` measures how closely on one layout).

    python benchmarks/warp_copies.py --demos <30-demo root> --out <root> --copies 4
"""

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from demo_copies import copies_parser, parse_copies_args, read_episodes, write_episodes
from distractor_copies import check_layout
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE
from lerobot_env_panda.kinematics import ArmIK
from lerobot_env_panda.panda_env import HOME_QPOS
from lerobot_env_panda.tasks.ring_insertion import JITTER, RING_ROW_Y, RING_SEGMENTS, RING_SLOTS_X, STAND_ROW_Y
from measure import CLOSED
from tqdm import tqdm

PERIOD = 2 * np.pi / RING_SEGMENTS  # the ring looks the same every 30 deg
IK_TOLERANCE = 1e-3  # m: a moved pose the arm cannot reach closer than this makes the layout redrawn
DRAWS = 20  # layouts tried per copy before giving up on a demo


@dataclass(frozen=True)
class Move:
    """A new layout as moves from a demo's: the red ring's place (x, y, m) and yaw (rad), the red stand's place."""

    ring: np.ndarray
    yaw: float
    stand: np.ndarray


def draw_move(env_state: np.ndarray, names: list[str], rng: np.random.Generator) -> Move:
    """A layout of the red ring and stand drawn as the task draws them, in the slots they have in the demo."""
    ring, stand = (env_state[0, names.index(f"red_{obj}_pos_x") :][:2] for obj in ("ring", "stand"))
    slots = np.asarray(RING_SLOTS_X)
    new = [
        np.array([slots[np.argmin(np.abs(slots - xy[0]))], row]) + rng.uniform(-JITTER, JITTER, 2)
        for xy, row in ((ring, RING_ROW_Y), (stand, STAND_ROW_Y))
    ]
    yaw = rng.uniform(-PERIOD / 2, PERIOD / 2) - env_state[0, names.index("red_ring_yaw")]
    return Move(new[0] - ring, float(yaw), new[1] - stand)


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
        env = gym.make("lerobot_env_panda/RingInsertion-v0", obs_type="state")
        self.ik = ArmIK(env.unwrapped.model, rest_qpos=HOME_QPOS)
        env.close()
        self.names = names

    def joints(self, q: np.ndarray, closed_from: int, ring: np.ndarray, stand: np.ndarray, move: Move):
        """`q` (frames, 7) moved: each pose by its reach (before `closed_from`) or carry progress. Returns the new
        joints, the grip site's old and new positions (frames, 3) and the worst IK miss (m)."""
        poses = [self.ik.site_pose(qi) for qi in q]
        pos = np.array([p for p, _ in poses])
        reach = np.maximum.accumulate(
            1 - np.clip(np.linalg.norm(pos[:, :2] - ring, axis=1) / np.linalg.norm(pos[0, :2] - ring), 0, 1)
        )
        reach[closed_from:] = 1.0
        carry = progress(pos[:, :2], ring, stand)
        carry[:closed_from] = 0.0
        shift = reach[:, None] * ((1 - carry)[:, None] * move.ring + carry[:, None] * move.stand)
        moved, new_pos, miss = np.empty_like(q), np.empty_like(pos), 0.0
        for i, (qi, (p, rot)) in enumerate(zip(q, poses, strict=True)):
            target = p + [*shift[i], 0.0]
            self.ik.rest = qi  # the null-space pull keeps the recorded posture, not the expert's home one
            moved[i] = self.ik.solve(qi, target, _rz(reach[i] * move.yaw) @ rot, iters=30, tol=1e-5)
            new_pos[i] = self.ik.site_pose(moved[i])[0]
            miss = max(miss, float(np.linalg.norm(new_pos[i] - target)))
        return moved, pos, new_pos, miss

    def __call__(self, episode: dict[str, np.ndarray], move: Move) -> tuple[dict[str, np.ndarray], float]:
        """The episode moved to the layout `move` describes, and the worst IK miss (m) of its poses."""
        n, env_state = self.names, episode[OBS_ENV_STATE].astype(float)
        ring0 = env_state[0, n.index("red_ring_pos_x") :][:2].copy()
        stand = env_state[0, n.index("red_stand_pos_x") :][:2].copy()
        closed = np.flatnonzero(episode[ACTION][:, 7] < CLOSED)
        if not len(closed):
            raise SystemExit("an episode never closes the gripper: not a finished RingInsertion demo")
        state, action = episode[OBS_STATE].astype(float), episode[ACTION].astype(float)
        state[:, :7], grip, new_grip, miss_s = self.joints(state[:, :7], closed[0], ring0, stand, move)
        action[:, :7], _, _, miss_a = self.joints(action[:, :7], closed[0], ring0, stand, move)

        out = env_state.copy()
        r = n.index("red_ring_pos_x")
        carry = progress(env_state[:, r : r + 2], ring0, stand)[:, None]
        ring_shift = (1 - carry) * move.ring + carry * move.stand
        out[:, r : r + 2] += ring_shift
        y = n.index("red_ring_yaw")
        out[:, y] = (env_state[:, y] + move.yaw + PERIOD / 2) % PERIOD - PERIOD / 2
        s = n.index("red_stand_pos_x")
        out[:, s : s + 2] += move.stand
        if "red_ring_from_grip_x" in n:  # the offsets, from the moved ring, grip site and peg
            g, p = n.index("red_ring_from_grip_x"), n.index("red_ring_from_peg_top_x")
            out[:, g : g + 3] += np.c_[ring_shift, np.zeros(len(out))] - (new_grip - grip)
            out[:, p : p + 2] += ring_shift - move.stand
        dtype = episode[OBS_STATE].dtype
        return {
            **episode,
            OBS_STATE: state.astype(dtype),
            ACTION: action.astype(dtype),
            OBS_ENV_STATE: out.astype(dtype),
        }, max(miss_s, miss_a)


def write_warp_copies(demos: Path, out: Path, copies: int, seed: int = 0) -> dict:
    """Write the demos and `copies` moved copies of each (all of the first copy, then all of the next, ...) to
    `out`, through a `.partial` directory renamed into place when complete. A layout whose moved poses the arm
    cannot reach within `IK_TOLERANCE` is redrawn."""
    if copies < 1:
        raise SystemExit(f"--copies must be at least 1, not {copies}")
    source, keys, episodes = read_episodes(demos)
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    check_layout(names)
    if any(name.startswith("fine_") for name in names):
        raise SystemExit(f"{demos} has fine offsets: only demos without --fine-offsets can be moved")
    warp, rng = Warp(names), np.random.default_rng(seed)
    moved, redrawn, misses = [], 0, []
    for _ in tqdm(range(copies), desc="moved copies", unit="set"):
        for index, episode in enumerate(episodes):
            for _ in range(DRAWS):
                copy, miss = warp(episode, draw_move(episode[OBS_ENV_STATE], names, rng))
                if miss < IK_TOLERANCE:
                    break
                redrawn += 1
            else:
                raise SystemExit(f"episode {index}: no layout of {DRAWS} drawn reachable within {IK_TOLERANCE} m")
            moved.append(copy)
            misses.append(miss)
    write_episodes(out, source, keys, [*episodes, *moved])
    return {
        "episodes": len(episodes) + len(moved),
        "frames": sum(len(e[OBS_ENV_STATE]) for e in episodes) * (copies + 1),
        "layouts_redrawn": redrawn,
        "ik_miss_mm_max": 1000 * max(misses),
    }


def main() -> None:
    parser = copies_parser(
        __doc__, "root of a RingInsertion state dataset", "moved copies of each demo, beside the demo itself"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the drawn layouts")
    args = parse_copies_args(parser)
    print(write_warp_copies(args.demos, args.out, args.copies, args.seed))


if __name__ == "__main__":
    main()

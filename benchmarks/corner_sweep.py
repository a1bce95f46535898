"""The pick's hard corner of RingInsertion-v0, probed in the simulator: is it the red ring's yaw or its place?

`pick_coverage.py` found the rings not picked concentrated where the red ring lies in the middle slot, on
the robot's side of its row (y < 0.15 m) and turned clockwise (yaw < 0). This rolls a checkpoint out (the
loop of `rollout.py`) on the 50 evaluation layouts (seeds from 100000), once as the seed lays each out and
once per variant with the red ring re-posed before the first step, the rest of the layout unchanged: its
yaw set to each of `YAWS`, its yaw mirrored (-yaw), or its y mirrored about its row's centre line (a
corner ring moves to the far side of the row). Every variant stays inside the layouts' ranges. An episode
stops once the ring is picked or after `PICK_STEPS` steps (the expert picks it by step 68). If the misses
follow the yaw, the corner is the ring's orientation; if they follow the place, its position.

Results in `results/corner_sweep_<name>.{json,md,png}`.

    python benchmarks/corner_sweep.py --name relative_all_seed2 --checkpoint qil=runs/.../pretrained_model act=...
"""

import argparse
import json

import gymnasium as gym
import matplotlib
import numpy as np
from lerobot.utils.import_utils import register_third_party_plugins

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

register_third_party_plugins()
from lerobot_env_panda.experts.base import nearest_yaw  # noqa: E402
from lerobot_env_panda.scene import GRIP_SITE  # noqa: E402
from lerobot_env_panda.tasks.base import quat_yaw, yaw_quat  # noqa: E402
from lerobot_env_panda.tasks.ring_insertion import RING_ROW_Y  # noqa: E402
from measure import CLOSED  # noqa: E402
from pick_coverage import in_corner  # noqa: E402
from report import mcnemar_p  # noqa: E402
from ring_arrangements import EVAL_SEED, HERE, TASK, layout  # noqa: E402
from rollout import ensembled_overrides, roll_out_sets, steps  # noqa: E402

EPISODES = 50
YAWS = (-12, 0, 12)  # deg, inside the 12-gon's [-15, 15) symmetric range
PICK_STEPS = 100


def variants() -> dict[str, dict]:
    return {
        "as laid out": {},
        **{f"yaw {y:+d}": {"yaw": np.radians(y)} for y in YAWS},
        "yaw mirrored": {"mirror_yaw": True},
        "y mirrored": {"mirror_y": True},
    }


def repose(env: gym.Env, yaw: float | None = None, mirror_yaw: bool = False, mirror_y: bool = False) -> None:
    """Make the env's next resets lay the red ring out at `yaw` or at minus its own, and/or with its y
    mirrored about its row's centre line."""
    task = env.unwrapped.task_spec
    randomize = type(task).randomize.__get__(task)  # the class's, so repeated calls do not stack

    def reposed(model, data, rng):
        randomize(model, data, rng)
        adr = model.joint("ring_red").qposadr[0]
        if mirror_y:
            data.qpos[adr + 1] = 2 * RING_ROW_Y - data.qpos[adr + 1]
        new_yaw = -quat_yaw(data.qpos[adr + 3 : adr + 7]) if mirror_yaw else yaw
        if new_yaw is not None:
            data.qpos[adr + 3 : adr + 7] = yaw_quat(new_yaw)

    task.randomize = reposed


def attempt(policy, pre, post, env, seed: int, change: dict) -> dict:
    """Whether the ring was picked, and where and how the hand first closed: the grip site's horizontal
    distance from the ring's centre (mm) and its yaw less the ring's, modulo the 12-gon's 30 deg (deg;
    the expert closes at 0 and 0)."""
    repose(env, **change)
    close = {}
    for i, (action, info, state, _) in enumerate(steps(policy, pre, post, env, seed)):
        if not close and action[-1] < CLOSED:
            grip = env.unwrapped.data.site(GRIP_SITE).xmat.reshape(3, 3)
            turn = np.arctan2(grip[1, 0], grip[0, 0]) - np.arctan2(state["ring_rot"][1, 0], state["ring_rot"][0, 0])
            close = {
                "offset_mm": round(float(np.linalg.norm(state["grip_pos"][:2] - state["ring_pos"][:2])) * 1000, 1),
                "yaw_error_deg": round(float(np.degrees(nearest_yaw(turn, 0.0, np.pi / 6))), 1),
            }
        if info["subtasks"]["ring_picked"] or i + 1 >= PICK_STEPS:
            return {"picked": bool(info["subtasks"]["ring_picked"]), **close}
    return {"picked": False, **close}


def layout_groups() -> dict[str, list[int]]:
    """The evaluation seeds with the red ring in the corner, elsewhere in the middle slot, in the other slots."""
    env = gym.make(f"lerobot_env_panda/{TASK}", obs_type="state")
    poses = {s: layout(s, env)[1] for s in range(EVAL_SEED, EVAL_SEED + EPISODES)}
    env.close()
    return {
        "corner": [s for s, p in poses.items() if in_corner(p)],
        "rest of the middle slot": [s for s, p in poses.items() if p["slot"] == 1 and not in_corner(p)],
        "slots 0 and 2": [s for s, p in poses.items() if p["slot"] != 1],
    }


def sweep(checkpoint: str, layouts: dict[str, list[int]]) -> dict[str, dict[str, list[dict]]]:
    """Per variant and layout group, `attempt`'s result per seed; the checkpoint is loaded once."""
    sets = {
        f"{v}, {g}": [(s, change) for s in seeds] for v, change in variants().items() for g, seeds in layouts.items()
    }
    done = roll_out_sets(
        checkpoint,
        TASK,
        lambda policy, pre, post, env, item: attempt(policy, pre, post, env, *item),
        sets,
        ensembled_overrides(checkpoint),
    )
    return {v: {g: done[f"{v}, {g}"] for g in layouts} for v in variants()}


def write(name: str, layouts: dict, attempts: dict) -> None:
    """`attempts`: per checkpoint label, `sweep`'s result."""
    stem = HERE / "results" / f"corner_sweep_{name}"
    stem.with_suffix(".json").write_text(json.dumps({"layouts": layouts, "attempts": attempts}, indent=1) + "\n")
    groups, labels = list(layouts), list(variants())
    picked = {  # per checkpoint, variant and group: whether each ring was picked
        c: {v: {g: [e["picked"] for e in es] for g, es in by.items()} for v, by in r.items()}
        for c, r in attempts.items()
    }
    lines = [
        f"### Rings picked with the red ring re-posed: `corner_sweep.py --name {name}`",
        "",
        f"Evaluation layouts (seeds {EVAL_SEED}-{EVAL_SEED + EPISODES - 1}) by where the red ring lies: "
        + "; ".join(f"{g} {len(layouts[g])}" for g in groups)
        + f" (the corner's: {', '.join(map(str, layouts['corner']))})"
        + f". Ensembled, QIL `prior`; an episode stops at the pick or after {PICK_STEPS} steps.",
        "",
        "| red ring | " + " | ".join(f"{ckpt}, {g}" for ckpt in picked for g in groups) + " |",
        "|---" * (1 + len(picked) * len(groups)) + "|",
    ]
    for label in labels:
        cells = [f"{sum(picked[c][label][g])} / {len(picked[c][label][g])}" for c in picked for g in groups]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "All 50 layouts: rings picked, and the episodes picked only re-posed / only as laid out (exact McNemar p).",
        "",
        "| red ring | " + " | ".join(picked) + " |",
        "|---" * (1 + len(picked)) + "|",
    ]
    for label in labels:
        cells = []
        for c in picked:
            posed, laid = (sum((picked[c][v][g] for g in groups), []) for v in (label, labels[0]))
            only = [sum(a and not b for a, b in zip(x, y, strict=True)) for x, y in ((posed, laid), (laid, posed))]
            cells.append(
                f"{sum(posed)}" + ("" if label == labels[0] else f" ({only[0]} / {only[1]}, {mcnemar_p(*only):.2g})")
            )
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Where the hand first closed (all 50 layouts, medians): mm from the ring's centre and |yaw error| in deg"
        " to the nearest pair of faces, in the episodes picked / not picked (the expert: 0 and 0).",
        "",
        "| red ring | "
        + " | ".join(f"{c}: mm, picked / not" for c in picked)
        + " | "
        + " | ".join(f"{c}: deg, picked / not" for c in picked)
        + " |",
        "|---" * (1 + 2 * len(picked)) + "|",
    ]
    for label in labels:
        cells = []
        for key in ("offset_mm", "yaw_error_deg"):
            for c in attempts:
                es = [e for g in groups for e in attempts[c][label][g] if key in e]
                cells.append(
                    " / ".join(
                        f"{np.median([abs(e[key]) for e in es if e['picked'] is ok]):.1f}"
                        if any(e["picked"] is ok for e in es)
                        else "-"
                        for ok in (True, False)
                    )
                )
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    stem.with_suffix(".md").write_text("\n".join(lines) + "\n")
    fig, axes = plt.subplots(1, len(groups), figsize=(5 * len(groups), 3.6), sharey=True)
    for ax, g in zip(np.atleast_1d(axes), groups, strict=True):
        for ckpt, by_variant in picked.items():
            ax.plot(labels, [np.mean(by_variant[label][g]) for label in labels], "o-", label=ckpt)
        ax.set_title(f"{g} ({len(layouts[g])} layouts)")
        ax.tick_params(axis="x", rotation=35)
        ax.set_ylim(-0.05, 1.05)
    np.atleast_1d(axes)[0].set_ylabel("share of rings picked")
    np.atleast_1d(axes)[0].legend()
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True)
    parser.add_argument("--checkpoint", nargs="+", required=True, metavar="LABEL=PATH")
    args = parser.parse_args()
    bad = [spec for spec in args.checkpoint if "=" not in spec]
    if bad:
        parser.error(f"--checkpoint {bad[0]!r}: expected LABEL=PATH, e.g. qil=runs/.../pretrained_model")
    layouts = layout_groups()
    attempts = {label: sweep(path, layouts) for label, path in (spec.split("=", 1) for spec in args.checkpoint)}
    write(args.name, layouts, attempts)


if __name__ == "__main__":
    main()

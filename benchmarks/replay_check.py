"""Do the copies `lerobot-panda-move-demos` makes still do the task when the simulator plays them?

A moved copy is made by kinematics alone: its joint targets are never simulated, and the arm's lag, the grasp
and the contacts are the demo's. A policy trained on copies that fail in physics learns motions that fail.
This remakes the copies the CLI writes from a demos dataset (`moved_demos.moved_copies`, the same `--copies`
and `--seed`, so the same layouts) and plays, open loop, each on a fresh env:

- the demo on its own layout (the control: the simulator is deterministic, so it should succeed);
- the moved copy's joint targets on the moved layout;
- the unmoved demo's joint targets on the moved layout (what the copy's move is for).

The demos must be `lerobot-panda-record`'s, whose layout seeds `moved_layouts.layout_seeds` finds. Each
play holds its last target for up to `HOLD` more steps, as the recorded episode stops at its success step.
`lerobot-panda-move-demos --verify` makes the same check of each copy and redraws the layouts that fail.

    python benchmarks/replay_check.py --demos runs/cpu-ring-lift/data/ringinsertion_v0 --copies 4

Results in `results/replay_check_<task>.{json,md,png}`.
"""

import argparse
import collections
import json
from pathlib import Path

import matplotlib
import numpy as np
from lerobot.utils.constants import ACTION, OBS_ENV_STATE
from lerobot_env_panda.episodes import read_episodes
from lerobot_env_panda.moved_demos import layout_of, moved_copies
from lerobot_env_panda.moved_layouts import HOLD, layout_seeds, plays_out

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).parent
PLAYS = ("demo, own layout", "moved copy, moved layout", "unmoved demo, moved layout")


def check(demos: Path, copies: int, seed: int = 0) -> dict:
    source, _, episodes = read_episodes(demos)
    names = list(source.meta.features[OBS_ENV_STATE]["names"])
    task = layout_of(names).task
    seeds = layout_seeds(demos, task, [e[OBS_ENV_STATE][0] for e in episodes])
    own = [plays_out(task, s, None, e[ACTION], e[OBS_ENV_STATE][0]) for s, e in zip(seeds, episodes, strict=True)]
    played = []
    for index, move, copy, _, _ in moved_copies(episodes, names, copies, seed):
        start = copy[OBS_ENV_STATE][0]
        played.append(
            {
                "demo": index,
                "layout_seed": seeds[index],
                "pick_move_mm": 1000 * float(np.linalg.norm(move.pick)),
                "goal_move_mm": 1000 * float(np.linalg.norm(move.goal)),
                "yaw_deg": float(np.rad2deg(move.yaw)),
                PLAYS[1]: plays_out(task, seeds[index], move, copy[ACTION], start),
                PLAYS[2]: plays_out(task, seeds[index], move, episodes[index][ACTION], start),
            }
        )
    return {
        "task": task,
        "demos": len(episodes),
        "copies": copies,
        "seed": seed,
        "hold_steps": HOLD,
        PLAYS[0]: own,
        "moved": played,
    }


def summary(result: dict) -> dict:
    return {
        PLAYS[0]: float(np.mean(result[PLAYS[0]])),
        **{name: float(np.mean([e[name] for e in result["moved"]])) for name in PLAYS[1:]},
    }


def write(result: dict, demos: Path) -> None:
    task, rates = result["task"], summary(result)
    out = HERE / "results" / f"replay_check_{task}"
    out.with_suffix(".json").write_text(json.dumps({**result, "summary": rates}, indent=1))
    lines = [
        f"# {task}: demos and their moved copies played open loop in the simulator",
        "",
        f"`python benchmarks/replay_check.py --demos {demos} --copies {result['copies']} --seed {result['seed']}`:"
        f" {result['demos']} demos, {len(result['moved'])} moved copies (the layouts `lerobot-panda-move-demos`"
        f" draws with these arguments); each play holds its last joint target for up to {result['hold_steps']}"
        " more steps.",
        "",
        "| played | on | success |",
        "|---|---|---|",
        *(f"| {name.split(', ')[0]} | {name.split(', ')[1]} | {100 * rate:.0f}% |" for name, rate in rates.items()),
    ]
    failed = collections.Counter(e["demo"] for e in result["moved"] if not e[PLAYS[1]])
    listed = ", ".join(f"demo {d} ({n} of {result['copies']})" for d, n in sorted(failed.items()))
    lines += ["", f"Moved copies that fail: {listed or 'none'}."]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(8, 3.2))
    demos = np.arange(result["demos"])
    for name, colour, offset in ((PLAYS[1], "tab:blue", -0.2), (PLAYS[2], "tab:grey", 0.2)):
        wins = np.bincount([e["demo"] for e in result["moved"] if e[name]], minlength=result["demos"])
        ax.bar(demos + offset, wins, width=0.4, color=colour, label=name)
    ax.set(xlabel="demo (episode index)", ylabel=f"of its {result['copies']} moved layouts done", xticks=demos[::2])
    ax.set_title(f"{task}: joint targets played open loop in the simulator", fontsize=10)
    ax.set_ylim(0, result["copies"] + 1.5)  # room for the legend above the bars
    ax.legend(fontsize=8, ncol=2, loc="upper center")
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", type=Path, required=True, help="root of a StackCubes or RingInsertion state dataset")
    parser.add_argument("--copies", type=int, default=4, help="moved copies of each demo, as the CLI's")
    parser.add_argument("--seed", type=int, default=0, help="seed of the drawn layouts, as the CLI's")
    args = parser.parse_args()
    result = check(args.demos, args.copies, args.seed)
    write(result, args.demos)
    print(json.dumps(summary(result), indent=1))


if __name__ == "__main__":
    main()

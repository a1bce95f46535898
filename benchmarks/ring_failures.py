"""Where a RingInsertion-v0 checkpoint fails: how far off the peg's axis it brings the ring.

Rolls the checkpoint out in the loop of `rollout.py` and classifies every episode from the simulator:

- `inserted`: success;
- `not picked`: the red ring was never lifted in the fingers;
- `held at time-out`: the gripper was still commanded closed when the episode ended (`held_around_peg`
  counts those that end with the ring's bottom over 1 mm down the peg: in its mouth, neither pushed on
  nor let go; `held_on_table` those whose ring is back at rest on the table: it slipped out of the
  fingers on the way and the hand stayed closed);
- `stuck on the peg`: let go with the ring's centre over the peg (within the ring's inner radius of
  its axis) but not slid down it: it rests on the peg's top or is jammed on it;
- `dropped off the peg`: let go elsewhere.

The peg leaves the ring 4.5 mm of clearance, so what decides an insertion is the ring's horizontal offset from
the peg's axis when its bottom reaches the peg's top. Per episode it records that offset (`entry_offset_mm`,
the first step a held ring's bottom is below the top with the ring over the peg), the smallest offset while
the held ring was above the top (`best_offset_mm`: how well the policy aims before it lowers) and the path of
(offset, ring bottom above the peg top) while held, drawn in the figure. At the entry it also splits the
offset into where the ring sits in the hand (`in_hand_mm`, from the grip site) and where the hand is
(`hand_mm`, the grip site from the peg's axis), and whether the hand is off the axis the same way the ring
sits in it (`hand_adds`, their horizontal directions less than 90 deg apart: it adds the pinch's error instead
of making up for it), and where the hand first closed (`pinch_mm`: the grip site's horizontal distance from
the ring's centre at the first step commanding the gripper closed). From the best aim to the entry it splits
the ring's move the same way (`descent_split`): did the hand carry it off the axis, or did it shift in the
fingers? And it reads the offset at heights on the way down from the held path (`descent_profile`, for every
file), as `descent_offsets.py` reads the demos. Results in
`benchmarks/results/ring_failures_<name>.{json,md,png}`.

`--peg-nose MM` asks what a more forgiving stand would give the same checkpoint: every peg gets a
bullet nose (the upper half of an ellipsoid, the peg's radius wide and MM tall, on the flat top) that
steers a ring lowered a little off the axis onto the peg. The demos are unchanged by it (the expert
centres the ring on the axis before lowering it, so the ring does not touch the nose).

    python benchmarks/ring_failures.py --checkpoint <pretrained_model> --name qil_cpu \
        --set n_action_steps=1 --set temporal_ensemble_coeff=0.01
"""

import argparse
import collections
import json
from pathlib import Path

import matplotlib
import numpy as np
from lerobot.utils.import_utils import register_third_party_plugins

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

register_third_party_plugins()
from lerobot_env_panda.tasks import TASKS  # noqa: E402
from lerobot_env_panda.tasks.ring_insertion import (  # noqa: E402
    COLOURS,
    PEG_RADIUS,
    PEG_TOP,
    RING_HALF_HEIGHT,
    RING_INNER,
    RING_OUTER,
    RingInsertion,
)
from measure import CLOSED  # noqa: E402
from rollout import roll_out_sets, steps  # noqa: E402

HERE = Path(__file__).parent
TASK = "RingInsertion-v0"
OUTCOMES = ("inserted", "not picked", "held at time-out", "stuck on the peg", "dropped off the peg")
CLEARANCE_MM = 1000 * (RING_INNER - PEG_RADIUS)
DESCENT_KEYS = tuple(f"descent_{p}{o}_mm" for p in ("hand", "in_hand") for o in ("", "_out"))
# heights of the ring's bottom over the peg's top (mm) at which descent_profile reads the offset: the carry ends
# about 100 mm up, and the expert re-centres the ring over the axis about 20 mm up (its `align_low`)
PROFILE_HEIGHTS_MM = (90.0, 80.0, 60.0, 40.0, 20.0, 10.0)
IN_MOUTH_MM = -1.0  # a held ring's bottom this far below the peg top (mm) is around the peg, not on its top
ON_TABLE_MM = 1000 * RING_HALF_HEIGHT + 1.0  # a ring's centre below this height (mm) rests on the table
# a ring whose centre is farther than this (mm) from the peg's axis does not overlap the peg: coming down there
# (a ring slipping out of the fingers, one lowered beside the stand) is no entry onto the peg
NEAR_PEG_MM = 1000 * (RING_OUTER + PEG_RADIUS)


def nosed_task(nose: float) -> str:
    """Register RingInsertion with a `nose`-tall (m) bullet nose on every peg; returns its task name."""

    class NosedPegs(RingInsertion):
        name = f"RingInsertion-nose{1000 * nose:g}mm"

        def objects_xml(self) -> str:
            xml = super().objects_xml()
            size = f"{PEG_RADIUS} {PEG_RADIUS} {nose}"
            geom = f'  <geom class="object" type="ellipsoid" size="{size}" pos="0 0 {PEG_TOP}"/>\n'
            for colour in COLOURS:
                head = f'<body name="stand_{colour}" pos="0.5 0 0">\n'
                xml = xml.replace(head, head + geom)
            return xml

    TASKS[NosedPegs.name] = NosedPegs
    return NosedPegs.name


def rollout(policy, pre, post, env, seed: int) -> dict:
    path, entry, best, info, state, action, split, pinch = [], None, None, {}, {}, None, {}, None
    start = None  # (ring in the hand, hand) at the best aim above the peg's top
    for action, info, state, _ in steps(policy, pre, post, env, seed):
        if pinch is None and action[-1] < CLOSED:
            pinch = round(1000 * float(np.linalg.norm(state["grip_pos"][:2] - state["ring_pos"][:2])), 2)
        offset = 1000 * float(np.linalg.norm(state["ring_pos"][:2] - state["peg_pos"][:2]))
        above = 1000 * float(state["ring_pos"][2] - RING_HALF_HEIGHT - PEG_TOP)
        if not (info["subtasks"]["ring_picked"] and action[-1] < CLOSED):
            continue
        path.append((round(offset, 2), round(above, 2)))
        in_hand, hand = (state["ring_pos"] - state["grip_pos"])[:2], (state["grip_pos"] - state["peg_pos"])[:2]
        if above > 0:
            if best is None or offset < best:
                best, start = offset, (in_hand, hand)
        elif entry is None and len(path) > 1 and path[-2][1] > 0 and offset <= NEAR_PEG_MM:
            entry = offset
            split = {
                "in_hand_mm": round(1000 * float(np.linalg.norm(in_hand)), 2),
                "hand_mm": round(1000 * float(np.linalg.norm(hand)), 2),
                "hand_adds": bool(in_hand @ hand > 0),
                **(descent_split(start, in_hand, hand) if start is not None else {}),
            }
    final_offset = 1000 * float(np.linalg.norm(state["ring_pos"][:2] - state["peg_pos"][:2]))
    if info["is_success"]:
        outcome = "inserted"
    elif not info["subtasks"]["ring_picked"]:
        outcome = "not picked"
    elif action[-1] < CLOSED:
        outcome = "held at time-out"
    else:
        outcome = "stuck on the peg" if final_offset < 1000 * RING_INNER else "dropped off the peg"
    return {
        "seed": seed,
        "outcome": outcome,
        "entry_offset_mm": entry,
        "best_offset_mm": best,
        "final_offset_mm": round(final_offset, 2),
        "final_ring_z_mm": round(1000 * float(state["ring_pos"][2]), 2),
        "held_path": path,
        "pinch_mm": pinch,
        **split,
    }


def descent_split(start: tuple, in_hand: np.ndarray, hand: np.ndarray) -> dict:
    """From the best aim above the peg's top (mostly the hover that ends the carry) to the entry, what moved
    the ring off the axis: the hand (`descent_hand_mm`, the grip site's horizontal move relative to the
    peg) or the ring in the hand (`descent_in_hand_mm`, its move relative to the grip site), and how much of
    each went outwards along the ring's offset at the entry (`*_out_mm`: the move's component on that unit
    vector; the two add up to the ring's own outward move). `start` is (ring in the hand, hand) there."""
    start_in_hand, start_hand = start
    moves = {"hand": hand - start_hand, "in_hand": in_hand - start_in_hand}
    out = (in_hand + hand) / max(float(np.linalg.norm(in_hand + hand)), 1e-9)
    split = {}
    for part, move in moves.items():
        split[f"descent_{part}_mm"] = round(1000 * float(np.linalg.norm(move)), 2)
        split[f"descent_{part}_out_mm"] = round(1000 * float(move @ out), 2)
    return split


def descent_profile(episode: dict) -> dict[float, float] | None:
    """The ring's offset from the peg's axis (mm) at the last held step at or above each of PROFILE_HEIGHTS_MM
    before the entry, and at the entry (key 0.0), read from the held path; None if it was not lowered onto the
    peg. A height the ring last passed away from the peg (a policy that carries lower) has None."""
    if not lowered(episode):
        return None
    path = episode["held_path"]
    k = next(i for i in range(1, len(path)) if path[i][1] <= 0 < path[i - 1][1] and path[i][0] <= NEAR_PEG_MM)
    profile = {}
    for height in PROFILE_HEIGHTS_MM:
        steps_above = [offset for offset, above in path[:k] if above >= height]
        profile[height] = steps_above[-1] if steps_above and steps_above[-1] <= NEAR_PEG_MM else None
    return {**profile, 0.0: path[k][0]}


def profile_medians(episodes: list[dict], outcome: str) -> dict[str, float | None]:
    """The median offset at each height (descent_profile, the entry as "0") over the episodes with this outcome
    lowered onto the peg."""
    profiles = [p for e in episodes if e["outcome"] == outcome and (p := descent_profile(e))]
    return {f"{h:g}": _stat([p[h] for p in profiles if p[h] is not None], 50) for h in (*PROFILE_HEIGHTS_MM, 0.0)}


def _stat(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def summary(episodes: list[dict]) -> dict:
    counts = collections.Counter(e["outcome"] for e in episodes)
    entry = [e["entry_offset_mm"] for e in episodes if lowered(e)]
    best = [e["best_offset_mm"] for e in episodes if e["best_offset_mm"] is not None]
    ends = [e["held_path"][-1] for e in episodes if e["outcome"] == "held at time-out" and e["held_path"]]
    inserted, failed = entered(episodes, True), entered(episodes, False)
    return {
        "episodes": len(episodes),
        "outcomes": {o: counts[o] for o in OUTCOMES},
        "entry_offset_mm_median": _stat(entry, 50),
        "entry_within_clearance": sum(v <= CLEARANCE_MM for v in entry),
        "lowered_onto_peg": len(entry),
        "best_offset_mm_median": _stat(best, 50),
        "best_offset_mm_p90": _stat(best, 90),
        "held_around_peg": sum(o < 1000 * RING_INNER and a < IN_MOUTH_MM for o, a in ends),
        "held_on_table": sum(
            e["outcome"] == "held at time-out" and e["final_ring_z_mm"] < ON_TABLE_MM for e in episodes
        ),
        **{
            f"in_hand_mm_median_{kind}": _stat([e["in_hand_mm"] for e in split], 50)
            for kind, split in (("inserted", inserted), ("failed", failed))
        },
        **{
            f"pinch_mm_median_{kind}": _stat(pinches(episodes, picked), 50)
            for kind, picked in (("picked", True), ("not_picked", False))
        },
        "hand_adds_inserted": sum(e["hand_adds"] for e in inserted),
        "hand_adds_failed": sum(e["hand_adds"] for e in failed),
        "descent": {
            outcome: {
                key: _stat([e[key] for e in episodes if e["outcome"] == outcome and lowered(e) and key in e], 50)
                for key in DESCENT_KEYS
            }
            for outcome in ("inserted", "stuck on the peg")
        },
        "descent_profile": {o: profile_medians(episodes, o) for o in ("inserted", "stuck on the peg")},
    }


def pinches(episodes: list[dict], picked: bool) -> list[float]:
    """Where the hand first closed (mm off the ring's centre) in the episodes that did or did not pick the ring
    (files before `pinch_mm` have none)."""
    closed = [e for e in episodes if e.get("pinch_mm") is not None]
    return [e["pinch_mm"] for e in closed if (e["outcome"] != "not picked") == picked]


def lowered(episode: dict) -> bool:
    """Whether the held ring came down onto the peg: files written before NEAR_PEG_MM also hold entries far from
    it, of rings that fell out of the fingers."""
    return episode["entry_offset_mm"] is not None and episode["entry_offset_mm"] <= NEAR_PEG_MM


def entered(episodes: list[dict], inserted: bool) -> list[dict]:
    """The episodes lowered onto the peg (they have the entry's split; files before it did not) that did or did not
    insert."""
    return [e for e in episodes if lowered(e) and "in_hand_mm" in e and (e["outcome"] == "inserted") == inserted]


def _mm(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def outcome_table(summaries: dict) -> list[str]:
    """One row per layout set: the outcomes, then where the held ring went and how the aims and pinches ran."""
    lines = [
        "| layouts | episodes | " + " | ".join(OUTCOMES) + " | held, ring around the peg | held, ring back on the table"
        " | lowered onto the peg (entry offset <= clearance) | entry offset mm median | best aim mm median / p90 |"
        " ring in the hand at the entry, mm median: inserted / not | hand off the axis the ring's way: inserted / not |"
        " first closed, mm off the ring's centre, median: picked / not |",
        "|---" * (len(OUTCOMES) + 10) + "|",
    ]
    for name, s in summaries.items():
        cells = " | ".join(str(s["outcomes"][o]) for o in OUTCOMES)
        lines.append(
            f"| {name} | {s['episodes']} | {cells} | {s['held_around_peg']} | {s['held_on_table']} | "
            f"{s['lowered_onto_peg']} ({s['entry_within_clearance']}) | "
            f"{_mm(s['entry_offset_mm_median'])} | "
            f"{_mm(s['best_offset_mm_median'])} / {_mm(s['best_offset_mm_p90'])} | "
            f"{_mm(s.get('in_hand_mm_median_inserted'))} / {_mm(s.get('in_hand_mm_median_failed'))} | "
            f"{s.get('hand_adds_inserted', '-')} / {s.get('hand_adds_failed', '-')} | "
            f"{_mm(s.get('pinch_mm_median_picked'))} / {_mm(s.get('pinch_mm_median_not_picked'))} |"
        )
    return lines


def descent_profile_table(summaries: dict) -> list[str]:
    """The ring's offset from the peg's axis at each height on the way down, per layout set and outcome."""
    heights = (*PROFILE_HEIGHTS_MM, 0.0)
    lines = [
        "The ring's offset from the peg's axis on the way down, mm, median over the episodes lowered onto the peg:"
        " at the last held step at or above each height of its bottom over the peg's top, then at the entry:",
        "",
        "| layouts | outcome | " + " | ".join(f"{h:g} mm up" for h in PROFILE_HEIGHTS_MM) + " | entry |",
        "|---|---|" + "---|" * len(heights),
    ]
    for name, s in summaries.items():
        for outcome, d in s["descent_profile"].items():
            lines.append(f"| {name} | {outcome} | " + " | ".join(_mm(d[f"{h:g}"]) for h in heights) + " |")
    return lines


def descent_split_table(summaries: dict) -> list[str]:
    """What moved from the best aim to the entry, the hand or the ring in it; empty for files from before the
    split was measured."""
    rows = []
    for name, s in summaries.items():
        for outcome, d in s["descent"].items():
            if d["descent_hand_mm"] is None:  # files from before the split, or no such episode
                continue
            hand, ring = (f"{_mm(d[f'descent_{p}_mm'])} / {_mm(d[f'descent_{p}_out_mm'])}" for p in ("hand", "in_hand"))
            rows.append(f"| {name} | {outcome} | {hand} | {ring} |")
    if not rows:
        return []
    return [
        "From the best aim above the peg's top to the entry, medians (mm): what moved, the hand (the grip site"
        " relative to the peg) or the ring in the hand (relative to the grip site), and how far outwards (along"
        " the ring's offset at the entry):",
        "",
        "| layouts | outcome | hand moved / outwards | ring in the hand moved / outwards |",
        "|---|---|---|---|",
        *rows,
    ]


def write_markdown(out: Path, title: str, summaries: dict) -> str:
    lines = [title, "", f"Clearance between ring and peg: {CLEARANCE_MM:.1f} mm.", "", *outcome_table(summaries)]
    lines += ["", *descent_profile_table(summaries)]
    split = descent_split_table(summaries)
    lines += ["", *split] if split else []
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    return "\n".join(lines)


def plot(out: Path, episodes: dict[str, list[dict]]) -> None:
    """Left: best aim above the peg per layout set. Right: held paths of the unseen layouts by outcome."""
    fig, (hist, paths) = plt.subplots(1, 2, figsize=(10, 3.6))
    for name, eps in episodes.items():
        best = [e["best_offset_mm"] for e in eps if e["best_offset_mm"] is not None]
        hist.hist(best, bins=np.arange(0, 40.5, 1.0), alpha=0.6, label=name)
    hist.axvline(CLEARANCE_MM, color="k", ls="--", lw=1, label=f"clearance ({CLEARANCE_MM:.1f} mm)")
    hist.set_xlabel("smallest ring-peg axis offset while above the peg top (mm)")
    hist.set_ylabel("episodes")
    hist.legend(fontsize=8)
    colours = dict(zip(OUTCOMES, ("tab:green", "tab:grey", "tab:orange", "tab:red", "tab:purple"), strict=True))
    seen = set()
    for e in list(episodes.values())[-1]:
        if not e["held_path"]:
            continue
        offset, above = np.array(e["held_path"]).T
        label = None if e["outcome"] in seen else e["outcome"]
        seen.add(e["outcome"])
        paths.plot(offset, above, color=colours[e["outcome"]], lw=0.8, alpha=0.7, label=label)
    paths.axvline(CLEARANCE_MM, color="k", ls="--", lw=1)
    paths.axhline(0, color="k", lw=0.5)
    paths.set_xlim(0, 40)
    paths.set_ylim(-60, 60)
    paths.set_xlabel("ring-peg axis offset (mm)")
    paths.set_ylabel("ring bottom above the peg top (mm)")
    paths.set_title(f"{list(episodes)[-1]}: while held", fontsize=9)
    paths.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", help="pretrained_model directory to roll out")
    parser.add_argument("--summarize", action="store_true", help="only re-summarize results/ring_failures_<name>.json")
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="policy config override")
    parser.add_argument("--demo-seeds", type=int, default=30, help="the demos used seeds 0..N-1")
    parser.add_argument("--unseen-episodes", type=int, default=50, help="unseen seeds from 100000")
    parser.add_argument("--peg-nose", type=float, default=0.0, metavar="MM", help="what-if: a bullet nose on the pegs")
    parser.add_argument("--sort-distractors", action="store_true", help="the checkpoint saw the env's sort_distractors")
    args = parser.parse_args()
    out = HERE / "results" / f"ring_failures_{args.name}"
    if args.summarize:
        result = json.loads(out.with_suffix(".json").read_text())
        return write_results(out, {**result, "summary": {n: summary(e) for n, e in result["episodes"].items()}})
    if not args.checkpoint:
        parser.error("--checkpoint is required unless --summarize")
    overrides = {k: json.loads(v) for k, v in (item.split("=", 1) for item in args.set)}
    sets = {"demo layouts": range(args.demo_seeds), "unseen layouts": range(100_000, 100_000 + args.unseen_episodes)}
    task = nosed_task(args.peg_nose / 1000) if args.peg_nose else TASK
    episodes = roll_out_sets(args.checkpoint, TASK, rollout, sets, overrides, task, args.sort_distractors)
    summaries = {name: summary(eps) for name, eps in episodes.items()}
    write_results(
        out,
        {
            "checkpoint": args.checkpoint,
            "task": task,
            "overrides": overrides,
            "summary": summaries,
            "episodes": episodes,
        },
    )


def write_results(out: Path, result: dict) -> None:
    """`out`.json (the paths make it long, so it is compact), .md and .png."""
    out.with_suffix(".json").write_text(json.dumps(result, separators=(",", ":")))
    title = f"# {result.get('task', TASK)} failure modes: `{result['checkpoint']}` {result['overrides'] or ''}"
    print(write_markdown(out, title, result["summary"]))
    plot(out, result["episodes"])


if __name__ == "__main__":
    main()

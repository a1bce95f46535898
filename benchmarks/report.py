"""Aggregate benchmark results into `<profile>.json`, a markdown table and a Fig. 4-style PNG.

Subtask k's rate is P(max staged reward >= k): the panda env's reward counts the subtasks achieved so
far (latched), and each task's subtasks happen in order (grasp, then close/stack/insert). The spread is
the std over training seeds when there are several, else the binomial standard error over episodes.
"""

import json
import math
import statistics
from pathlib import Path

import matplotlib
from profiles import PROFILES

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SUBTASKS = {
    "BoxLid-v0": ("lid_grasped", "lid_closed"),
    "StackCubes-v0": ("cube_grasped", "cube_stacked"),
    "RingInsertion-v0": ("ring_picked", "ring_inserted"),
}


def first_subtask_done(episode: tuple) -> bool:
    """An episode's (success, max_reward): max_reward counts the subtasks achieved (they stay achieved); the
    last is the success itself (it ends the episode), so the one before it is read from the count without
    it: a lid closed without the grasp counts as closed, not as grasped."""
    success, max_reward = episode
    return max_reward - success >= 1


def per_seed_rate(runs: list[list], key) -> list[float]:
    """Each run's rate (in %) of a per-episode boolean (one run per training seed)."""
    return [100 * sum(map(key, r)) / len(r) for r in runs]


def discordant(a: list[bool], b: list[bool]) -> tuple[int, int, float]:
    """Episodes (same seeds, in order) that succeed only in `a`, only in `b`, and the exact two-sided McNemar p."""
    if len(a) != len(b):
        raise ValueError(f"paired evaluations must have as many episodes: {len(a)} vs {len(b)}")
    only_a = sum(x and not y for x, y in zip(a, b, strict=True))
    only_b = sum(y and not x for x, y in zip(a, b, strict=True))
    return only_a, only_b, mcnemar_p(only_a, only_b)


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar p: how likely a split at least this uneven is if either side is equally likely."""
    n = only_a + only_b
    tail = sum(math.comb(n, i) for i in range(min(only_a, only_b) + 1)) / 2**n
    return min(1.0, 2 * tail)


def _rate(runs: list[list], key) -> tuple[float, float]:
    """Mean and spread (in %) of a per-episode boolean over runs (one run per training seed)."""
    per_seed = per_seed_rate(runs, key)
    mean = statistics.mean(per_seed)
    if len(per_seed) > 1:
        return mean, statistics.stdev(per_seed)
    n = len(runs[0])
    return mean, 100 * math.sqrt(mean / 100 * (1 - mean / 100) / n)


_NOT_AVERAGED = ("n_chunks", "latency_paired")


def aggregate(results: list[dict]) -> list[dict]:
    rows = {}
    for r in results:
        for mode, ev in r["eval"].items():
            rows.setdefault((r["task"], r["policy"], mode), []).append((r, ev))
    table = []
    for (task, policy, mode), items in sorted(rows.items()):
        episodes = [list(zip(ev["success"], ev["max_reward"], strict=True)) for _, ev in items]
        success = _rate(episodes, lambda e: e[0])
        first, last = SUBTASKS[task]
        subtasks = {first: _rate(episodes, first_subtask_done), last: success}
        train = [r["train"] for r, _ in items]
        losses = [t["final_losses"] for t in train]
        # each seed's cost figures: the row shows their means, and QIL / ACT ratios pair the seeds both ran
        cost_per_seed = {
            r["seed"]: {
                "train_step_ms": r["train"]["train_step_ms_median"],
                "peak_rss_mb": r["train"]["peak_rss_mb"],
                **r["latency"][mode],
                "latency_paired": r.get("latency_paired", False),
            }
            for r, _ in items
        }
        costs = list(cost_per_seed.values())
        table.append(
            {
                "task": task,
                "policy": policy,
                "mode": mode,
                "seeds": [r["seed"] for r, _ in items],
                "n_episodes": len(episodes[0]),
                "success_pct": success,
                "success_pct_per_seed": per_seed_rate(episodes, lambda e: e[0]),
                "subtask_pct": subtasks,
                "params": train[0]["params"],
                "checkpoint_mb": train[0]["checkpoint_mb"],
                **{k: statistics.mean(c[k] for c in costs) for k in costs[0] if k not in _NOT_AVERAGED},
                "codebook_usage": _mean_of(losses, "codebook_usage"),
                "codebook_perplexity": _mean_of(losses, "codebook_perplexity"),
                # the perplexity above counts codes of sampled z_c (noise under collapse); this one the codes
                # of the encoder's means, logged by runs trained after it was added
                "mean_code_perplexity": _mean_of(losses, "mean_code_perplexity"),
                # KL of the chunk encoder's posterior from N(0, I) at the last step (QIL's kl_loss, ACT's
                # kld_loss): near 0 means the latent carries nothing about the chunk (posterior collapse)
                "latent_kl": _mean_of(losses, "kl_loss" if policy == "qil" else "kld_loss"),
                "cost_per_seed": cost_per_seed,
            }
        )
    return table


def _mean_of(dicts: list[dict], key: str) -> float | None:
    values = [d[key] for d in dicts if key in d]
    return statistics.mean(values) if values else None


_MOVED = {("RingInsertion-v0",): "the red ring and stand", ("StackCubes-v0",): "the red and green cubes"}


def markdown(profile, table: list[dict], machine: dict, missing: list[str], pairs: list[dict] = ()) -> str:
    executed = ", ".join(f"{k}={v}" for k, v in profile.eval_overrides.items()) or "the trained n_action_steps"
    data = f"{profile.n_demos} demos" + (" (listed seeds)" if profile.demo_seeds else "")
    data += "" if profile.expert_pauses else " (the expert without pauses)"
    data += " (the perturbed expert)" * profile.perturb_waypoints
    data += " (the expert pinching off-centre)" * profile.grasp_misses
    for n, what in (
        (profile.distractor_copies, "each with the distractors redrawn"),
        (profile.placing_copies, "each one's placing segment"),
        (profile.warp_copies, f"each moved to a new layout of {_MOVED.get(profile.tasks, 'its objects')}"),
    ):
        data += f" + {n} copies of {what}" if n else ""
    if profile.pinch_segments_from:
        data += f" + `{profile.pinch_segments_from[0]}`'s training data from the {profile.pinch_segments_from[1]} on"
    if profile.recovery_from:
        source, step = profile.recovery_from
        data = f"`{source}`'s training data" if PROFILES[source].chains_data else data
        data += f" + recovery episodes (driven by the `{source}` QIL at {step} steps"
        data += f", `{' '.join(profile.recovery_args)}`)" if profile.recovery_args else ")"
    offsets = " + object offsets" * profile.object_offsets + " (and fine ones)" * profile.fine_offsets
    observations = f"{profile.obs_type}{offsets} observations"
    if profile.action_type != "joint_pos":
        observations += f", `{profile.action_type}` actions"
    lines = [
        f"### Profile `{profile.name}`: {observations}, {data}, "
        f"{profile.steps} steps x batch {profile.batch_size}, {table[0]['n_episodes'] if table else 0} eval episodes",
        "",
        f"Machine: {machine['cores']} cores, {machine['memory_gb']} GB, {machine['cpu']}, Python {machine['python']}. "
        f"Evaluated with {executed}.",
        *([f"Not run yet: {'; '.join(missing)}."] if missing else []),
        "",
        "Success: mean ± std over the training seeds where a row has several (each seed's rate in brackets), "
        "else ± the binomial standard error over its episodes; the cost columns are means over the seeds.",
        "",
        "| task | policy | latent | seeds | success % | subtasks % | step ms | peak RSS MB | params | ckpt MB "
        "| select_action ms p50/p95 | chunk ms p50/p95 | codebook usage / perplexity / mean-code perplexity "
        "| latent KL |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in table:
        subtasks = ", ".join(f"{k} {m:.0f}±{s:.0f}" for k, (m, s) in row["subtask_pct"].items())
        codebook = "-"
        if row["codebook_usage"] is not None:
            means = row["mean_code_perplexity"]
            codebook = f"{row['codebook_usage']:.2f} / {row['codebook_perplexity']:.1f} / "
            codebook += "-" if means is None else f"{means:.1f}"
        kl = "-" if row["latent_kl"] is None else f"{row['latent_kl']:.3f}"
        m, s = row["success_pct"]
        per_seed = row["success_pct_per_seed"]
        seeds = f" ({', '.join(f'{v:.0f}' for v in per_seed)})" if len(per_seed) > 1 else ""
        lines.append(
            f"| {row['task']} | {row['policy']} | {row['mode']} | {', '.join(map(str, row['seeds']))} "
            f"| {m:.0f} ± {s:.0f}{seeds} | {subtasks} "
            f"| {row['train_step_ms']:.0f} | {row['peak_rss_mb']:.0f} | {row['params'] / 1e6:.2f}M "
            f"| {row['checkpoint_mb']:.1f} | {row['select_action_ms_p50']:.2f} / {row['select_action_ms_p95']:.2f} "
            f"| {row['chunk_ms_p50']:.2f} / {row['chunk_ms_p95']:.2f} | {codebook} | {kl} |"
        )
    return "\n".join(lines + ratio_lines(table) + versus_act_lines(list(pairs))) + "\n"


def ratio_lines(table: list[dict]) -> list[str]:
    """QIL / ACT per task and latent mode for the cost figures the issue's targets name (< 1 = QIL cheaper)."""
    latency_keys = ("select_action_ms_p50", "chunk_ms_p50")
    keys = ("train_step_ms", "peak_rss_mb", *latency_keys)
    rows = []
    for row in table:
        act = next((r for r in table if r["task"] == row["task"] and r["policy"] == "act"), None)
        if row["policy"] == "qil" and act is not None:
            paired = sorted(set(row["cost_per_seed"]) & set(act["cost_per_seed"]))
            if not paired:
                continue
            together = [s for s in paired if row["cost_per_seed"][s]["latency_paired"]]
            seeds = {k: together if k in latency_keys and together else paired for k in keys}
            ratios = " | ".join(f"{_paired_mean(row, seeds[k], k) / _paired_mean(act, seeds[k], k):.2f}" for k in keys)
            timed = ", ".join(map(str, together)) or "none"
            rows.append(f"| {row['task']} | {row['mode']} | {', '.join(map(str, paired))} | {ratios} | {timed} |")
    if not rows:  # no task has both policies (e.g. a QIL-only ablation)
        return []
    header = [
        "",
        "QIL / ACT (1.00 = equal, < 1 = QIL cheaper), means over the training seeds both policies ran. The last "
        "column names the seeds whose `select_action` the two were timed on taking turns in one process; where "
        "there are any, the latency ratios are over those alone. Without them the latencies were timed in each "
        "run's own session, hours apart on a machine whose speed drifts by tens of percent, and their ratio is "
        "not a comparison:",
        "",
        "| task | latent | seeds | " + " | ".join(keys) + " | latency timed together |",
    ]
    return [*header, "|---|---|---|" + "---|" * (len(keys) + 1), *rows]


def versus_act(results: list[dict]) -> list[dict]:
    """Per task, QIL latent mode and training seed both policies ran: the evaluation episodes (the same env
    seeds) that only QIL succeeds on, only ACT succeeds on, and the exact McNemar p of that split; where
    there are several seeds, also their sum (seed "all"; under "no difference" each seed's discordant
    episodes split evenly, so the sums are tested the same way)."""
    act = {(r["task"], r["seed"]): r["eval"]["default"] for r in results if r["policy"] == "act"}
    per_seed = {}
    for r in sorted((r for r in results if r["policy"] == "qil"), key=lambda r: (r["task"], r["seed"])):
        other = act.get((r["task"], r["seed"]))
        if other is None:
            continue
        for mode, ev in r["eval"].items():
            if ev.get("first_seed") != other.get("first_seed"):
                raise ValueError(f"{r['task']} seed {r['seed']}: QIL and ACT were evaluated on different env seeds")
            only_qil, only_act, p = discordant(ev["success"], other["success"])
            pair = {
                "task": r["task"],
                "mode": mode,
                "seed": r["seed"],
                "only_qil": only_qil,
                "only_act": only_act,
                "p": p,
            }
            per_seed.setdefault((r["task"], mode), []).append(pair)
    pairs = []
    for (task, mode), seeds in sorted(per_seed.items()):
        pairs += seeds
        if len(seeds) > 1:
            only_qil, only_act = sum(s["only_qil"] for s in seeds), sum(s["only_act"] for s in seeds)
            p = mcnemar_p(only_qil, only_act)
            pairs.append(
                {"task": task, "mode": mode, "seed": "all", "only_qil": only_qil, "only_act": only_act, "p": p}
            )
    return pairs


def versus_act_lines(pairs: list[dict]) -> list[str]:
    if not pairs:
        return []
    header = [
        "",
        "QIL vs ACT on the same evaluation episodes (same training seed): episodes only QIL / only ACT succeeds on "
        "(exact McNemar p); `all` sums the seeds:",
        "",
        "| task | latent | seed | only QIL / only ACT | p |",
        "|---|---|---|---|---|",
    ]
    rows = [
        f"| {p['task']} | {p['mode']} | {p['seed']} | {p['only_qil']} / {p['only_act']} | {p['p']:.2g} |" for p in pairs
    ]
    return [*header, *rows]


def _paired_mean(row: dict, seeds: list[int], key: str) -> float:
    return statistics.mean(row["cost_per_seed"][seed][key] for seed in seeds)


def figure(table: list[dict], path: Path, title: str) -> None:
    """Success per task and subtask, QIL (each latent mode) beside ACT, with the spread as error bars."""
    tasks = sorted({row["task"] for row in table})
    variants = sorted({(row["policy"], row["mode"]) for row in table})
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.2 * len(tasks), 3.6), squeeze=False)
    width = 0.8 / len(variants)
    for ax, task in zip(axes[0], tasks, strict=True):
        labels = [*SUBTASKS[task], "success"]
        for i, (policy, mode) in enumerate(variants):
            row = next((r for r in table if r["task"] == task and r["policy"] == policy and r["mode"] == mode), None)
            if row is None:  # a run of a partly finished profile
                continue
            values = [*row["subtask_pct"].values()]
            means = [v[0] for v in values]
            spreads = [v[1] for v in values]
            means.append(row["success_pct"][0])
            spreads.append(row["success_pct"][1])
            xs = [j + (i - (len(variants) - 1) / 2) * width for j in range(len(labels))]
            name = policy.upper() if policy == "act" else f"QIL ({mode})"
            ax.bar(xs, means, width, yerr=spreads, capsize=3, label=name)
        ax.set_xticks(range(len(labels)), labels, rotation=15)
        ax.set_ylim(0, 105)
        ax.set_title(task)
        ax.set_ylabel("success %")
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=8)  # below the bars, not over them
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_report(profile, results: list[dict], machine: dict, out_dir: Path, missing: list[str] = ()) -> None:
    """`missing`: the profile's runs not finished yet (a long profile is reported as it goes)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    table, pairs = aggregate(results), versus_act(results)
    payload = {
        "profile": profile.name,
        "machine": machine,
        "rows": table,
        "qil_vs_act": pairs,
        "runs": results,
        "missing": list(missing),
    }
    (out_dir / f"{profile.name}.json").write_text(json.dumps(payload, indent=1))
    (out_dir / f"{profile.name}.md").write_text(markdown(profile, table, machine, list(missing), pairs))
    figure(table, out_dir / f"{profile.name}.png", f"QIL vs ACT, profile {profile.name}")
    print((out_dir / f"{profile.name}.md").read_text())

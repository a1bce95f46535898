"""Several training seeds' checkpoints as one policy: their actions averaged at every control step.

    python benchmarks/seed_ensemble.py --name ring_lift_verified_qil --task RingInsertion-v0 \
        --checkpoint <seed 1's pretrained_model> <seed 2's> <seed 3's> [--episodes 50]

RingInsertion's aim over the peg is off by a steady amount per layout (3-9 mm, `correction_gain.py`), and which
layouts fail moves with the training seed. If those errors are each seed's own, averaging the seeds' actions
cancels part of them; if the seeds share them, it does not. Each checkpoint runs as the `cpu` profile evaluates
it (a new chunk every step, chunks averaged; QIL `prior`). The mean of the members' ensembled actions is the
ensembling of their mean chunks, both being the same weighted averages. Every checkpoint alone and the
ensemble run through the same control loop (`rollout.steps`) on the profile's evaluation seeds. Writes
`benchmarks/results/seed_ensemble_<name>.{json,md}`.
"""

import argparse
import json

import gymnasium as gym
import torch
from measure import load_checkpoint
from profiles import PROFILES
from report import discordant
from rollout import checkpoint_env_config, ensembled_overrides, steps
from run_benchmark import HERE, machine
from tqdm import tqdm


class MeanPolicy:
    """The members' (policy, pre, post) as one policy on raw observations: the mean of their actions."""

    def __init__(self, members: list[tuple]):
        self.members = members

    def reset(self) -> None:
        for policy, _, _ in self.members:
            policy.reset()

    def select_action(self, batch: dict) -> torch.Tensor:
        return torch.stack([post(policy.select_action(pre(dict(batch)))) for policy, pre, post in self.members]).mean(0)


def episode(policy, pre, post, env, seed: int) -> dict:
    """Success and the first subtask (the ring picked) of one episode."""
    *_, (_, info, _, _) = steps(policy, pre, post, env, seed)  # played to the end: the last step's info
    return {"success": bool(info["is_success"]), "subtasks": dict(info["subtasks"])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True, help="suffix of the results files")
    parser.add_argument("--task", required=True)
    parser.add_argument("--checkpoint", nargs="+", required=True, help="pretrained_model directories, one per seed")
    parser.add_argument("--episodes", type=int, default=PROFILES["cpu"].eval_episodes)
    args = parser.parse_args()
    if len(args.checkpoint) < 2:
        parser.error("an ensemble needs two checkpoints or more")
    env_cfgs = [checkpoint_env_config(c, args.task) for c in args.checkpoint]
    envs = {json.dumps(cfg.gym_kwargs, sort_keys=True) for cfg in env_cfgs}
    if len(envs) > 1:
        parser.error(f"the checkpoints were trained on different observations or actions: {sorted(envs)}")
    env_cfg = env_cfgs[0]  # the same for every member (checked above)
    members = [
        load_checkpoint(c, {"device": "cpu", **ensembled_overrides(c)}, env_cfg=env_cfg) for c in args.checkpoint
    ]
    seeds = range(PROFILES["cpu"].eval_seed, PROFILES["cpu"].eval_seed + args.episodes)
    identity = lambda x: x  # noqa: E731 -- the ensemble applies each member's own processors
    runs = {f"checkpoint {i + 1}": member for i, member in enumerate(members)}
    runs["ensemble"] = (MeanPolicy(members), identity, identity)
    env = gym.make(f"lerobot_env_panda/{args.task}", **env_cfg.gym_kwargs)
    try:
        episodes = {name: [episode(*run, env, s) for s in tqdm(seeds, desc=name)] for name, run in runs.items()}
    finally:
        env.close()
    first = next(iter(episodes["ensemble"][0]["subtasks"]))
    together = [e["success"] for e in episodes["ensemble"]]
    rows = []
    for name, eps in episodes.items():
        success = [e["success"] for e in eps]
        row = {"run": name, "success_pct": 100 * sum(success) / len(eps)}
        row[f"{first}_pct"] = 100 * sum(e["subtasks"][first] for e in eps) / len(eps)
        if name != "ensemble":
            row["only_ensemble_only_this_p"] = discordant(together, success)
        rows.append(row)
    out = HERE / "results" / f"seed_ensemble_{args.name}"
    payload = {"task": args.task, "checkpoints": args.checkpoint, "machine": machine(), "rows": rows}
    out.with_suffix(".json").write_text(json.dumps({**payload, "episodes": episodes}, indent=1))
    lines = [
        f"### {args.task}: {len(members)} training seeds' checkpoints alone and averaged, {args.episodes} episodes",
        "",
        *(f"Checkpoint {i + 1}: `{c}`." for i, c in enumerate(args.checkpoint)),
        "",
        f"| run | success % | {first} % | episodes only the ensemble / only this run succeeds on (McNemar p) |",
        "|---|---|---|---|",
    ]
    for row in rows:
        versus = row.get("only_ensemble_only_this_p")
        paired = "-" if versus is None else f"{versus[0]} / {versus[1]} ({versus[2]:.2g})"
        lines.append(f"| {row['run']} | {row['success_pct']:.0f} | {row[f'{first}_pct']:.0f} | {paired} |")
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print(out.with_suffix(".md").read_text())


if __name__ == "__main__":
    main()

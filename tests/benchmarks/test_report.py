"""The benchmark's report: the spread it prints and the training seeds it pools from other profiles."""

import argparse
import json
import sys
from dataclasses import replace
from importlib import import_module
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other


def _result(seed: int, successes: int, n: int = 50) -> dict:
    episodes = [True] * successes + [False] * (n - successes)
    latency = {k: 1.0 for k in ("select_action_ms_p50", "select_action_ms_p95", "chunk_ms_p50", "chunk_ms_p95")}
    return {
        "task": "StackCubes-v0",
        "policy": "act",
        "seed": seed,
        "train": {
            "train_step_ms_median": 200.0,
            "peak_rss_mb": 1800.0,
            "params": 10,
            "checkpoint_mb": 1.0,
            "final_losses": {},
        },
        "eval": {"default": {"success": episodes, "max_reward": [2 if s else 1 for s in episodes]}},
        "latency": {"default": latency},
    }


def test_the_spread_is_the_std_over_seeds_when_there_are_several():
    report = import_module("report")
    (one,) = report.aggregate([_result(1, 40)])
    assert one["seeds"] == [1]
    assert one["success_pct"] == pytest.approx((80.0, 100 * (0.8 * 0.2 / 50) ** 0.5))  # binomial SE
    (two,) = report.aggregate([_result(1, 40), _result(2, 30)])
    assert two["seeds"] == [1, 2]
    assert two["success_pct"] == pytest.approx((70.0, 2**0.5 * 10))  # stdev of 80 and 60
    assert two["success_pct_per_seed"] == [80.0, 60.0]
    assert two["subtask_pct"]["cube_grasped"] == pytest.approx((100.0, 0.0))


def test_the_report_pools_other_seeds_and_tasks_of_the_same_settings_only(tmp_path, monkeypatch):
    bench = import_module("run_benchmark")
    monkeypatch.setattr(bench, "HERE", tmp_path)
    base = bench.PROFILES["cpu"]
    extra = replace(base, name="extra", tasks=("StackCubes-v0", "RingInsertion-v0"), train_seeds=(1, 2), seeds_from=())
    main = replace(base, tasks=("StackCubes-v0", "BoxLid-v0"), seeds_from=("extra",))
    monkeypatch.setitem(bench.PROFILES, "extra", extra)
    run = bench.run_path(extra, "StackCubes-v0", "act", 2)
    run.mkdir(parents=True)
    (run / "result.json").write_text(json.dumps(_result(2, 30)))

    assert bench.report_tasks(main) == ["StackCubes-v0", "BoxLid-v0", "RingInsertion-v0"]
    runs = bench.planned_runs(main, bench.report_tasks(main), ["act"])
    assert [(owner.name, task, seed) for owner, task, _, seed in runs] == [
        ("cpu", "StackCubes-v0", 1),
        ("cpu", "BoxLid-v0", 1),
        ("extra", "StackCubes-v0", 2),  # seed 1 is main's own run
        ("extra", "RingInsertion-v0", 1),  # a task main lacks: every seed
        ("extra", "RingInsertion-v0", 2),
    ]
    assert [bench.finished(*run) is not None for run in runs] == [False, False, True, False, False]
    assert [bench.trains(main, owner) for owner, *_ in runs] == [True, True, False, False, False]  # pooled

    ring = bench.planned_runs(main, ["RingInsertion-v0"], ["act"])
    assert [(owner.name, task) for owner, task, _, _ in ring] == [("extra", "RingInsertion-v0")] * 2

    monkeypatch.setitem(bench.PROFILES, "extra", replace(extra, steps=base.steps + 1))
    with pytest.raises(SystemExit, match="differs from 'cpu'"):
        bench.planned_runs(main, ["StackCubes-v0"], ["act"])


def test_a_task_the_profile_does_not_report_is_refused_by_name(monkeypatch):
    bench = import_module("run_benchmark")
    # cpu-relative trains StackCubes and BoxLid and pools RingInsertion: all three are its tasks, no others
    monkeypatch.setattr(sys, "argv", ["run_benchmark.py", "--profile", "cpu-relative", "--tasks", "Door-v0"])
    with pytest.raises(SystemExit, match=r"reports tasks \['StackCubes-v0', 'BoxLid-v0', 'RingInsertion-v0'\], not"):
        bench.main()


def test_act_runs_come_from_act_from_when_only_qils_arguments_differ(monkeypatch):
    bench = import_module("run_benchmark")
    base = bench.PROFILES["cpu-pixels"]
    variant = replace(base, name="qil-variant", qil_args=("--policy.prior_weight=0.5",), act_from="cpu-pixels")
    runs = bench.planned_runs(variant, ["BoxLid-v0"], ["act", "qil"])
    assert [(owner.name, policy) for owner, _, policy, _ in runs] == [("cpu-pixels", "act"), ("qil-variant", "qil")]
    assert all(bench.trains(variant, owner) for owner, *_ in runs)  # ACT's missing seeds are trained into cpu-pixels
    more_seeds = bench.planned_runs(replace(variant, train_seeds=(1, 2)), ["BoxLid-v0"], ["act"])
    assert [(owner.name, seed) for owner, _, _, seed in more_seeds] == [("cpu-pixels", 1), ("cpu-pixels", 2)]

    monkeypatch.setitem(bench.PROFILES, "cpu-pixels", replace(base, steps=base.steps + 1))
    with pytest.raises(SystemExit, match="in more than QIL's arguments"):
        bench.planned_runs(variant, ["BoxLid-v0"], ["act"])


def test_an_ablation_on_fewer_tasks_reports_acts_runs_of_those_tasks_only():
    bench = import_module("run_benchmark")
    ablation = bench.PROFILES["cpu-kl10"]  # QIL-only, on two of cpu-4k's three tasks
    runs = bench.planned_runs(ablation, list(ablation.tasks), ["act"])
    assert [(owner.name, task) for owner, task, _, _ in runs] == [("cpu-4k", t) for t in ablation.tasks]
    with pytest.raises(SystemExit, match="a subset of its tasks"):  # a task cpu-4k never trained ACT on
        bench.run_owner(replace(ablation, tasks=("RingInsertion-v0", "NewTask-v0")), "act")


def test_subtasks_are_read_from_the_reward_count_and_the_success():
    report = import_module("report")
    result = _result(1, 0, n=4)
    # grasped and stacked; grasped only; nothing; stacked without the grasp being judged (reward 1)
    result["eval"]["default"] = {"success": [True, False, False, True], "max_reward": [2, 1, 0, 1]}
    (row,) = report.aggregate([result])
    assert row["subtask_pct"]["cube_stacked"][0] == row["success_pct"][0] == 50.0
    assert row["subtask_pct"]["cube_grasped"][0] == 50.0  # the first and second episodes


def test_the_latent_kl_column_reads_each_policys_own_loss_name():
    report = import_module("report")
    act, qil = _result(1, 40), _result(1, 40)
    act["train"]["final_losses"] = {"kld_loss": 0.002, "kl_loss": 5.0}  # ACT's own name is kld_loss
    qil["policy"], qil["train"]["final_losses"] = "qil", {"kl_loss": 0.0, "kld_loss": 5.0}
    rows = {row["policy"]: row for row in report.aggregate([act, qil])}
    assert rows["act"]["latent_kl"] == pytest.approx(0.002)
    assert rows["qil"]["latent_kl"] == 0.0  # a collapsed latent, not a missing value
    assert "| 0.000 |" in report.markdown(report.PROFILES["cpu"], [rows["qil"]], _MACHINE, [])


def test_the_codebook_column_shows_the_mean_code_perplexity_where_it_was_logged():
    report = import_module("report")
    collapsed, older = _result(1, 40), _result(2, 40)
    sampled = {"codebook_usage": 0.5, "codebook_perplexity": 12.7}
    collapsed["policy"], collapsed["train"]["final_losses"] = "qil", {**sampled, "mean_code_perplexity": 1.0}
    older["policy"], older["train"]["final_losses"] = "qil", sampled  # trained before the metric existed
    cells = [report.markdown(report.PROFILES["cpu"], report.aggregate([r]), _MACHINE, []) for r in (collapsed, older)]
    assert "| 0.50 / 12.7 / 1.0 |" in cells[0]
    assert "| 0.50 / 12.7 / - |" in cells[1]


_MACHINE = {"cores": 2, "memory_gb": 1.0, "cpu": "x", "python": "3.12"}


def test_cost_ratios_pair_the_seeds_both_policies_ran():
    report = import_module("report")
    act, qil1, qil2 = _result(1, 40), _result(1, 40), _result(2, 40)
    for r in (qil1, qil2):
        r["policy"] = "qil"
    qil2["train"]["train_step_ms_median"] = 600.0  # seed 2 only QIL has, trained on a slower day
    lines = report.ratio_lines(report.aggregate([act, qil1, qil2]))
    assert lines[-1] == "| StackCubes-v0 | default | 1 | 1.00 | 1.00 | 1.00 | 1.00 | none |"  # not 2.00 from the means


def test_compare_profiles_lists_each_seeds_success_and_the_spread_over_seeds(tmp_path, monkeypatch):
    bench, compare = import_module("run_benchmark"), import_module("compare_profiles")
    monkeypatch.setattr(bench, "HERE", tmp_path)
    a = replace(bench.PROFILES["cpu-demo"], name="a", train_seeds=(2,), seeds_from=("a-seed3",))
    a3 = replace(a, name="a-seed3", train_seeds=(3,), seeds_from=())  # a's report pools its seed 3
    b = replace(
        a3,
        name="b",
        train_seeds=(2,),
        qil_args=("--policy.prior_weight=1",),
        shared_args=(*a.shared_args, "--policy.chunk_size=40"),
    )
    for profile in (a, a3, b):
        monkeypatch.setitem(compare.PROFILES, profile.name, profile)
    for profile, seed, successes in ((a, 2, 20), (a3, 3, 30), (b, 2, 40)):
        run = bench.run_path(profile, "StackCubes-v0", "qil", seed)
        run.mkdir(parents=True)
        result = {**_result(seed, successes), "policy": "qil"}
        if profile is b:  # its first episode stacked without the grasp judged: reward 1, like a grasp alone
            result["eval"]["default"]["max_reward"][0] = 1
        (run / "result.json").write_text(json.dumps(result))

    rows = compare.rows(["a", "b"], "StackCubes-v0", "qil")
    assert [(r["profile"], r["success_pct_per_seed"]) for r in rows] == [("a", {2: 40.0, 3: 60.0}), ("b", {2: 80.0})]
    assert rows[1]["cube_grasped_pct_per_seed"] == {2: 98.0}  # as the report reads it: not grasped
    assert rows[0]["success_pct_std"] == pytest.approx(2**0.5 * 10)
    assert rows[1]["success_pct_std"] is None  # one seed: no spread claimed
    # b's seed 2 stacks episodes 0-39, a's 0-19: 20 by b alone, none by a alone, on the seed both ran
    assert rows[1]["only_here_only_first_p_per_seed"] == {2: (20, 0, pytest.approx(2 / 2**20))}
    assert rows[0]["only_here_only_first_p_per_seed"] == {}
    lines = compare.markdown(rows, "StackCubes-v0", "qil").splitlines()
    assert "prior_weight=1 chunk_size=40 |" in lines[-1]  # b's own arguments and the shared one it changes
    assert "chunk_size" not in lines[-2]


def test_compare_profiles_sets_a_profile_beside_another_ones_checkpoints_at_a_step(tmp_path, monkeypatch):
    bench, compare = import_module("run_benchmark"), import_module("compare_profiles")
    monkeypatch.setattr(bench, "HERE", tmp_path)
    long = replace(bench.PROFILES["cpu-ring-lift-verified"], name="long", train_seeds=(1, 2))
    short = replace(long, name="short", steps=4000, qil_args=(*long.qil_args, "--policy.kl_weight=1"))
    for profile in (long, short):
        monkeypatch.setitem(compare.PROFILES, profile.name, profile)
    for seed in (1, 2):  # long's runs at 12000 steps stack 30 episodes, its 4000-step checkpoints 10
        run = bench.run_path(long, "RingInsertion-v0", "qil", seed)
        (run / "curve").mkdir(parents=True)
        (run / "result.json").write_text(json.dumps({**_result(seed, 30), "policy": "qil"}))
        curve = _result(seed, 10)["eval"]["default"]
        (run / "curve" / "eval_4000_ensemble.json").write_text(json.dumps(curve))
    run = bench.run_path(short, "RingInsertion-v0", "qil", 1)
    run.mkdir(parents=True)
    result = {**_result(1, 20), "policy": "qil"}
    result["eval"] = {"prior": result["eval"]["default"]}
    (run / "result.json").write_text(json.dumps(result))

    rows = compare.rows(["long@4000", "short"], "RingInsertion-v0", "qil")
    assert [(r["profile"], r["mode"], r["success_pct_per_seed"]) for r in rows] == [
        ("long@4000", "prior", {1: 20.0, 2: 20.0}),  # the checkpoints at 4000 steps, not the runs' 60%
        ("short", "prior", {1: 40.0}),
    ]
    assert rows[1]["only_here_only_first_p_per_seed"] == {1: (10, 0, pytest.approx(2 / 2**10))}
    assert compare.rows(["long"], "RingInsertion-v0", "qil")[0]["success_pct_per_seed"] == {1: 60.0, 2: 60.0}
    with pytest.raises(SystemExit, match="no finished"):
        compare.rows(["long@8000"], "RingInsertion-v0", "qil")  # no evaluation at that step
    for bad in ("nope", "long@", "long@4k"):
        with pytest.raises(argparse.ArgumentTypeError, match="not a profile"):
            compare.profile_spec(bad)


def test_seeds_at_one_rate_share_one_label_in_the_compare_figure():
    compare = import_module("compare_profiles")
    assert compare.seed_labels({3: 84.0, 2: 80.0, 1: 80.0}) == {80.0: "seeds 1, 2", 84.0: "seed 3"}


def test_discordant_counts_each_sides_episodes_and_gives_the_exact_mcnemar_p():
    discordant = import_module("report").discordant
    a = [True, True, True, False, False, True]
    b = [True, False, False, True, False, True]
    assert discordant(a, b) == (2, 1, pytest.approx(1.0))  # 3 discordant, 2 vs 1: p = 2 * 4/8, capped at 1
    assert discordant([True] * 6, [False] * 6) == (6, 0, pytest.approx(2 / 64))
    assert discordant([True], [True]) == (0, 0, 1.0)  # no discordant episode: nothing to tell apart
    with pytest.raises(ValueError, match="as many episodes"):
        discordant([True], [True, False])


def test_qil_is_paired_with_act_on_the_same_seed_and_episodes():
    report = import_module("report")
    act, qil, lone = _result(1, 3, n=6), _result(1, 0, n=6), _result(2, 6, n=6)
    qil["policy"] = lone["policy"] = "qil"
    qil["eval"] = {
        "prior": {"success": [True, False, False, False, True, True], "max_reward": [2, 1, 1, 1, 2, 2]},
        "recent_actions": {"success": [True] * 6, "max_reward": [2] * 6},
    }
    qil["latency"] = dict.fromkeys(qil["eval"], act["latency"]["default"])
    lone["eval"] = {"recent_actions": lone["eval"]["default"]}
    pairs = report.versus_act([act, qil, lone])  # seed 2 has no ACT run: not paired
    assert [(p["mode"], p["seed"], p["only_qil"], p["only_act"]) for p in pairs] == [
        ("prior", 1, 2, 2),  # ACT succeeds on the first three episodes, QIL on the first and the last two
        ("recent_actions", 1, 3, 0),
    ]
    assert pairs[1]["p"] == pytest.approx(2 / 8)
    act2 = _result(2, 0, n=6)
    pooled = [p for p in report.versus_act([act, qil, lone, act2]) if p["mode"] == "recent_actions"]
    assert [(p["seed"], p["only_qil"], p["only_act"]) for p in pooled] == [(1, 3, 0), (2, 6, 0), ("all", 9, 0)]
    assert pooled[-1]["p"] == pytest.approx(2 / 2**9)
    assert "| StackCubes-v0 | recent_actions | 1 | 3 / 0 | 0.25 |" in report.markdown(
        report.PROFILES["cpu"], report.aggregate([act, qil]), _MACHINE, [], pairs
    )
    qil["eval"]["prior"]["first_seed"], act["eval"]["default"]["first_seed"] = 1000, 2000
    with pytest.raises(ValueError, match="different env seeds"):
        report.versus_act([act, qil])


@pytest.mark.parametrize(
    ("profile", "data"),
    [
        ("cpu-4k-ring-relative", "30 demos, "),
        ("cpu-4k-ring-copies", "30 demos + 4 copies of each with the distractors redrawn, "),
        ("cpu-4k-ring-placing", "30 demos + 4 copies of each one's placing segment, "),
        ("cpu-4k-ring-warp", "30 demos + 4 copies of each moved to a new layout of the red ring and stand, "),
        ("cpu-demo-relative-warp", "30 demos + 4 copies of each moved to a new layout of the red and green cubes, "),
        (
            "cpu-4k-ring-warp-recovery",
            "`cpu-4k-ring-warp`'s training data + recovery episodes (driven by the `cpu-4k-ring-warp` QIL at 4000 "
            "steps, `--new-layouts 1000 30`), ",
        ),
    ],
)
def test_the_report_heading_names_what_the_profile_trains_on(profile, data):
    report = import_module("report")
    heading = report.markdown(report.PROFILES[profile], [], _MACHINE, []).splitlines()[0]
    assert f"observations, {data}{report.PROFILES[profile].steps} steps" in heading


def test_a_run_of_some_tasks_keeps_the_other_tasks_rows_in_the_report(tmp_path, monkeypatch):
    bench = import_module("run_benchmark")
    monkeypatch.setattr(bench, "HERE", tmp_path)
    profile = replace(bench.PROFILES["cpu"], name="two-tasks", tasks=("StackCubes-v0", "BoxLid-v0"), seeds_from=())
    monkeypatch.setitem(bench.PROFILES, "two-tasks", profile)
    run = bench.run_path(profile, "StackCubes-v0", "act", 1)
    run.mkdir(parents=True)
    (run / "result.json").write_text(json.dumps(_result(1, 30)))
    monkeypatch.setattr(
        sys, "argv", ["run_benchmark.py", "--profile", "two-tasks", "--tasks", "BoxLid-v0", "--report-only"]
    )
    bench.main()
    report = (tmp_path / "results" / "two-tasks.md").read_text()
    assert "| StackCubes-v0 | act |" in report  # the task this call did not name
    assert "BoxLid-v0 act seed 1" in report  # listed under "Not run yet"


def test_latency_ratios_use_the_timing_of_both_policies_together_where_it_exists(tmp_path, monkeypatch):
    bench, report = import_module("run_benchmark"), import_module("report")
    monkeypatch.setattr(bench, "HERE", tmp_path)
    profile = replace(bench.PROFILES["cpu"], tasks=("StackCubes-v0",), train_seeds=(1, 2))
    act1, qil1, act2, qil2 = _result(1, 3), _result(1, 3), _result(2, 3), _result(2, 3)
    for qil in (qil1, qil2):
        qil["policy"], qil["eval"] = "qil", {"prior": qil["eval"]["default"]}
        qil["latency"] = {"prior": {**qil["latency"]["default"], "chunk_ms_p50": 4.0}}  # its own session: 4x ACT
    timing = {k: 1.0 for k in ("select_action_ms_p50", "select_action_ms_p95", "chunk_ms_p95")}
    together = {"act": {"default": {**timing, "chunk_ms_p50": 2.0}}, "qil": {"prior": {**timing, "chunk_ms_p50": 1.0}}}
    bench.run_path(profile, "StackCubes-v0", "qil", 1).parent.mkdir(parents=True)
    bench.run_path(profile, "StackCubes-v0", "qil", 1).with_name("latency_seed1.json").write_text(json.dumps(together))
    owners = {("StackCubes-v0", p, s): profile for p in ("act", "qil") for s in (1, 2)}

    # seed 2 has no paired timing and no checkpoints to make one from: it keeps its runs' own timings
    results = bench.with_paired_latency([act1, qil1, act2, qil2], owners, measure=True)
    assert [r["latency_paired"] for r in results] == [True, True, False, False]
    assert results[1]["latency"]["prior"]["chunk_ms_p50"] == 1.0
    assert results[3]["latency"]["prior"]["chunk_ms_p50"] == 4.0
    assert not bench.run_path(profile, "StackCubes-v0", "qil", 2).with_name("latency_seed2.json").exists()
    lines = report.ratio_lines(report.aggregate(results))
    assert lines[-1].startswith("| StackCubes-v0 | prior | 1, 2 |") and lines[-1].endswith("| 1 |")
    assert lines[-1].split(" | ")[-2] == "0.50"  # chunk ms over seed 1 alone: 1 against 2, not seed 2's 4 vs 1
    apart = report.ratio_lines(report.aggregate(results[2:]))
    assert apart[-1].endswith("| 4.00 | none |")

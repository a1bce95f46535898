"""Benchmark profiles derived from others change exactly the argument they name."""

import sys
from dataclasses import replace
from importlib import import_module
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other


def test_a_derived_profile_changes_the_argument_it_names_and_nothing_else():
    profiles = import_module("profiles")
    base, derived = profiles.PROFILES["cpu-demo"].shared_args, profiles.PROFILES["cpu-demo-chunk40"].shared_args
    assert [a for a in derived if a not in base] == ["--policy.chunk_size=40"]
    assert [a for a in base if a not in derived] == ["--policy.chunk_size=20"]


def test_replacing_an_argument_the_profile_lacks_is_refused():
    profiles = import_module("profiles")
    with pytest.raises(ValueError, match="chunk_size=30"):
        profiles._replace_arg(("--steps=10",), "--policy.chunk_size=30", "--policy.chunk_size=40")


def test_a_grip_pose_profile_records_and_evaluates_in_that_action_space():
    from profiles import PROFILES
    from run_benchmark import env_args

    assert "--env.action_type=grip_pose" in env_args(PROFILES["cpu-4k-ring-grip-pose"], "RingInsertion-v0")
    assert not any(a.startswith("--env.action_type") for a in env_args(PROFILES["cpu"], "RingInsertion-v0"))


@pytest.mark.parametrize(
    ("name", "env_flag", "record_flag"),
    [
        ("cpu-4k-ring-sorted", "--env.sort_distractors=true", "--sort-distractors"),
        ("cpu-4k-ring-fine", "--env.fine_offsets=true", "--fine-offsets"),
    ],
)
def test_an_observation_option_profile_records_and_evaluates_with_it(monkeypatch, name, env_flag, record_flag):
    import measure
    from profiles import PROFILES
    from run_benchmark import env_args, record_demos

    profile = PROFILES[name]
    assert env_flag in env_args(profile, "RingInsertion-v0")
    assert env_flag not in env_args(PROFILES["cpu-4k-ring-relative"], "RingInsertion-v0")
    commands = []
    monkeypatch.setattr(measure.subprocess, "run", lambda cmd, **kw: commands.append(cmd))
    record_demos(profile, "RingInsertion-v0")
    record_demos(PROFILES["cpu-4k-ring-relative"], "RingInsertion-v0")
    assert record_flag in commands[0] and "--object-offsets" in commands[0] and record_flag not in commands[1]


def test_fine_offsets_without_the_offsets_are_refused():
    from profiles import PROFILES

    with pytest.raises(ValueError, match="`fine_offsets` needs `object_offsets`"):
        replace(PROFILES["cpu"], fine_offsets=True)


@pytest.mark.parametrize(
    ("name", "flag"), [("cpu-4k-ring-perturbed", "--perturb-waypoints"), ("cpu-4k-ring-nopause", "--no-pauses")]
)
def test_another_expert_profile_records_with_the_flag_and_evaluates_without(monkeypatch, name, flag):
    import measure
    from profiles import PROFILES
    from run_benchmark import env_args, record_demos

    profile = PROFILES[name]
    assert env_args(profile, "RingInsertion-v0") == env_args(PROFILES["cpu-4k-ring-relative"], "RingInsertion-v0")
    commands = []
    monkeypatch.setattr(measure.subprocess, "run", lambda cmd, **kw: commands.append(cmd))
    record_demos(profile, "RingInsertion-v0")
    record_demos(PROFILES["cpu-4k-ring-relative"], "RingInsertion-v0")
    assert flag in commands[0] and flag not in commands[1]


def test_a_listed_seeds_profile_records_exactly_those_seeds(monkeypatch):
    import measure
    from profiles import PROFILES, SPREAD_DEMO_SEEDS
    from run_benchmark import record_demos

    commands = []
    monkeypatch.setattr(measure.subprocess, "run", lambda cmd, **kw: commands.append(cmd))
    record_demos(PROFILES["cpu-4k-ring-spread"], "RingInsertion-v0")
    record_demos(PROFILES["cpu-4k-ring-corner"], "RingInsertion-v0")
    listed, consecutive = commands
    assert listed[listed.index("--seed-list") + 1] == ",".join(map(str, SPREAD_DEMO_SEEDS)) and "--seed" not in listed
    assert consecutive[consecutive.index("--seed") + 1] == "1171" and "--seed-list" not in consecutive
    assert PROFILES["cpu-4k-ring-corner"].demo_layouts == tuple(range(1171, 1201))


def test_listed_demo_seeds_must_be_as_many_as_the_demos():
    from dataclasses import replace

    from profiles import PROFILES

    with pytest.raises(ValueError, match="must list `n_demos` seeds"):
        replace(PROFILES["cpu-4k-ring-spread"], n_demos=10)


def test_the_spread_profile_lists_the_seeds_spread_demos_chooses():
    """The profile's seeds are `spread_demos.py`'s output on today's env, and they spread wider than seeds 0-29:
    a nearer nearest demo for the evaluation layouts at the median and the worst."""
    import spread_demos
    from profiles import SPREAD_DEMO_SEEDS

    assert spread_demos.spread_seeds() == SPREAD_DEMO_SEEDS
    evaluation = spread_demos.features(range(100_000, 100_050))
    spread, consecutive = spread_demos.gaps(SPREAD_DEMO_SEEDS, evaluation), spread_demos.gaps(range(30), evaluation)
    assert spread["median"] < consecutive["median"] and spread["max"] < consecutive["max"]


def test_every_profile_pools_and_shares_only_runs_of_its_own_settings():
    """A profile's `seeds_from` and `act_from` partners must differ from it only in what pooling allows, else its
    report would mix settings; `planned_runs` exits on such a pair, so one mistyped profile fails here first."""
    from profiles import PROFILES
    from run_benchmark import planned_runs, report_tasks

    for profile in PROFILES.values():
        runs = planned_runs(profile, report_tasks(profile), ["qil", "act"])
        assert {task for _, task, _, _ in runs} == set(report_tasks(profile)), profile.name
    pooled = planned_runs(PROFILES["cpu-demo-relative-all"], report_tasks(PROFILES["cpu-demo-relative-all"]), ["qil"])
    assert {(owner.name, task) for owner, task, _, _ in pooled} == {
        ("cpu-demo-relative-all", "BoxLid-v0"),
        ("cpu-demo-relative-all", "RingInsertion-v0"),
        ("cpu-demo-relative", "StackCubes-v0"),
    }


@pytest.mark.parametrize(
    ("module", "writer", "profile_name", "suffix", "task_arg", "field", "clash"),
    [
        (
            "placing_copies",
            "write_placing_copies",
            "cpu-4k-ring-placing",
            "_placing4",
            True,
            "placing_copies",
            "distractor_copies",
        ),
        (
            "lerobot_env_panda.moved_demos",
            "write_moved_copies",
            "cpu-4k-ring-warp",
            "_warp4",
            False,
            "warp_copies",
            "placing_copies",
        ),
    ],
)
def test_a_copies_profile_trains_on_copies_made_once_beside_its_demos(
    monkeypatch, tmp_path, module, writer, profile_name, suffix, task_arg, field, clash
):
    import importlib
    from dataclasses import replace

    import run_benchmark
    from profiles import PROFILES

    written = []
    monkeypatch.setattr(run_benchmark, "record_demos", lambda profile, task: tmp_path / "ring")
    monkeypatch.setattr(
        importlib.import_module(module), writer, lambda *args, **kwargs: written.append((*args, kwargs["copies"]))
    )
    profile = PROFILES[profile_name]
    assert run_benchmark.training_data(profile, "RingInsertion-v0") == tmp_path / f"ring{suffix}"
    task = ("RingInsertion-v0",) if task_arg else ()
    assert written == [(*task, tmp_path / "ring", tmp_path / f"ring{suffix}", 4)]
    (tmp_path / f"ring{suffix}").mkdir()
    run_benchmark.training_data(profile, "RingInsertion-v0")
    assert len(written) == 1  # made once
    with pytest.raises(ValueError, match=f"`{field}` (copies|moves)"):
        replace(profile, **{clash: 4})


def test_verified_copies_are_written_beside_the_unverified_ones_and_need_warp_copies(monkeypatch, tmp_path):
    from dataclasses import replace

    import run_benchmark
    from lerobot_env_panda import moved_demos
    from profiles import PROFILES

    written = []
    monkeypatch.setattr(run_benchmark, "record_demos", lambda profile, task: tmp_path / "ring")
    monkeypatch.setattr(moved_demos, "write_moved_copies", lambda *args, **kwargs: written.append(kwargs))
    profile = replace(PROFILES["cpu-4k-ring-warp"], verify_copies=True)
    assert run_benchmark.training_data(profile, "RingInsertion-v0") == tmp_path / "ring_warp4v"
    assert written == [{"copies": 4, "verify": True}]
    with pytest.raises(ValueError, match="`verify_copies` verifies moved copies: set `warp_copies`"):
        replace(PROFILES["cpu-4k-ring-relative"], verify_copies=True)


def test_warp_copies_are_refused_for_another_task_or_fine_offsets():
    from dataclasses import replace

    from profiles import PROFILES

    profile = PROFILES["cpu-4k-ring-warp"]
    assert replace(profile, tasks=("StackCubes-v0",)).warp_copies == 4  # the two tasks it can move
    for change in ({"tasks": ("BoxLid-v0",)}, {"fine_offsets": True}, {"sort_distractors": True}):
        with pytest.raises(ValueError, match="`warp_copies` moves RingInsertion .* or StackCubes state demos"):
            replace(profile, **change)


def test_a_recovery_profile_with_demo_repeats_joins_the_recoveries_to_the_repeated_demos(monkeypatch, tmp_path):
    import demo_copies
    import run_benchmark
    from profiles import PROFILES

    profile = PROFILES["cpu-ring-relative-recovery-demos3"]
    (tmp_path / "qil_seed1" / "train" / "checkpoints" / "004000" / "pretrained_model").mkdir(parents=True)
    monkeypatch.setattr(run_benchmark, "HERE", tmp_path)
    monkeypatch.setattr(run_benchmark, "run_path", lambda *args: tmp_path / "qil_seed1")
    monkeypatch.setattr(run_benchmark, "record_demos", lambda profile, task: tmp_path / "ring")
    repeats, commands = [], []
    monkeypatch.setattr(demo_copies, "repeat_demos", lambda demos, out, times: repeats.append((demos, times)))
    monkeypatch.setattr(run_benchmark.subprocess, "run", lambda cmd, **kw: commands.append(cmd))
    run_benchmark.training_data(profile, "RingInsertion-v0")
    assert repeats == [(tmp_path / "ring", 3)]
    (command,) = commands
    assert command[command.index("--demos") + 1] == str(tmp_path / "ring_x3")
    with pytest.raises(ValueError, match="`demo_repeats` repeats a recovery profile's demos"):
        replace(PROFILES["cpu-4k-ring-relative"], demo_repeats=3)


def test_a_recovery_profile_driven_by_a_moved_copies_checkpoint_joins_its_recoveries_to_those_copies(
    monkeypatch, tmp_path
):
    import run_benchmark
    from profiles import PROFILES

    profile = PROFILES["cpu-4k-ring-warp-recovery"]
    (tmp_path / "qil_seed1" / "train" / "checkpoints" / "004000" / "pretrained_model").mkdir(parents=True)
    (tmp_path / "ring_warp4").mkdir()  # the driver's training data, made when it was trained
    monkeypatch.setattr(run_benchmark, "HERE", tmp_path)
    monkeypatch.setattr(run_benchmark, "run_path", lambda *args: tmp_path / "qil_seed1")
    monkeypatch.setattr(run_benchmark, "record_demos", lambda profile, task: tmp_path / "ring")
    commands = []
    monkeypatch.setattr(run_benchmark.subprocess, "run", lambda cmd, **kw: commands.append(cmd))
    run_benchmark.training_data(profile, "RingInsertion-v0")
    (command,) = commands
    assert command[command.index("--demos") + 1] == str(tmp_path / "ring_warp4")
    assert command[command.index("--checkpoint") + 1].endswith("004000/pretrained_model")


def test_repeated_demos_are_the_demos_over_again(tmp_path, ring_expert_frames):
    from demo_copies import repeat_demos
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from tests.benchmarks.conftest import write_ring_demos

    write_ring_demos(tmp_path / "demos", [ring_expert_frames[:30], ring_expert_frames[30:50]])
    repeat_demos(tmp_path / "demos", tmp_path / "x3", 3)
    table = LeRobotDataset("local/x3", root=tmp_path / "x3").hf_dataset.with_format("numpy")
    recorded = np.array([f["action"] for f in ring_expert_frames[:50]])
    np.testing.assert_array_equal(np.asarray(table["action"]), np.concatenate([recorded] * 3))
    assert list(np.unique(np.asarray(table["episode_index"]), return_counts=True)[1]) == [30, 20] * 3
    with pytest.raises(SystemExit, match="at least 2"):
        repeat_demos(tmp_path / "demos", tmp_path / "x1", 1)

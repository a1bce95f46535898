"""Benchmark profiles derived from others change exactly the argument they name."""

import sys
from importlib import import_module
from pathlib import Path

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


def test_a_sorted_distractors_profile_records_and_evaluates_with_them(monkeypatch):
    import measure
    from profiles import PROFILES
    from run_benchmark import env_args, record_demos

    profile = PROFILES["cpu-4k-ring-sorted"]
    assert "--env.sort_distractors=true" in env_args(profile, "RingInsertion-v0")
    assert "--env.sort_distractors=true" not in env_args(PROFILES["cpu-4k-ring-relative"], "RingInsertion-v0")
    commands = []
    monkeypatch.setattr(measure.subprocess, "run", lambda cmd, **kw: commands.append(cmd))
    record_demos(profile, "RingInsertion-v0")
    assert "--sort-distractors" in commands[0] and "--object-offsets" in commands[0]


def test_a_perturbed_demos_profile_records_with_the_flag_and_evaluates_without(monkeypatch):
    import measure
    from profiles import PROFILES
    from run_benchmark import env_args, record_demos

    profile = PROFILES["cpu-4k-ring-perturbed"]
    assert env_args(profile, "RingInsertion-v0") == env_args(PROFILES["cpu-4k-ring-relative"], "RingInsertion-v0")
    commands = []
    monkeypatch.setattr(measure.subprocess, "run", lambda cmd, **kw: commands.append(cmd))
    record_demos(profile, "RingInsertion-v0")
    record_demos(PROFILES["cpu-4k-ring-relative"], "RingInsertion-v0")
    assert "--perturb-waypoints" in commands[0] and "--perturb-waypoints" not in commands[1]

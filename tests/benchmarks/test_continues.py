"""A profile that `continues` another copies that profile's run and resumes the copy to its own step count."""

import json
from dataclasses import replace
from pathlib import Path

import measure
import pytest
import run_benchmark
from profiles import PROFILES

LONG = PROFILES["cpu-ring-lift-verified-chunk40"]
SHORT = PROFILES[LONG.continues]
TASK = "RingInsertion-v0"


def _trained_short_run() -> Path:
    """A finished 4000-step run of SHORT's QIL seed 1, as lerobot-train and run_benchmark leave it."""
    out = run_benchmark.run_path(SHORT, TASK, "qil", 1) / "train"
    model = out / "checkpoints" / "004000" / "pretrained_model"
    model.mkdir(parents=True)
    (model / "train_config.json").write_text(json.dumps({"steps": SHORT.steps}))
    (model / "model.safetensors").write_bytes(b"0" * 1024)
    (out / "checkpoints" / "last").symlink_to("004000")
    measure.train_log(out).write_text("num_learnable_params=7\nstep:4K loss:0.5 updt_s:0.2 data_s:0.01\n")
    out.with_suffix(".json").write_text("{}")
    return out


def test_a_continued_run_resumes_a_copy_to_its_steps_and_leaves_the_source_as_it_was(tmp_path, monkeypatch):
    monkeypatch.setattr(run_benchmark, "HERE", tmp_path)
    source = _trained_short_run()
    before = {p: p.read_bytes() for p in source.parent.rglob("*") if p.is_file()}
    commands = []
    monkeypatch.setattr(measure, "run_tracked", lambda cmd, log, append: commands.append(cmd) or {})
    out = run_benchmark.run_path(LONG, TASK, "qil", 1) / "train"
    interrupted = out.with_name("train.partial")  # a copy cut short before: redone, not resumed
    interrupted.mkdir(parents=True)
    (interrupted / "stale").write_text("")

    run_benchmark.train(LONG, TASK, "qil", 1, run_benchmark.data_root(LONG, TASK))

    assert not interrupted.exists() and not (out / "stale").exists()
    (cmd,) = commands
    assert f"--config_path={out}/checkpoints/last/pretrained_model/train_config.json" in cmd
    assert {"--resume=true", f"--steps={LONG.steps}", f"--output_dir={out}"} <= set(cmd)
    assert (out / "checkpoints" / "last").is_symlink()  # the copy's own last checkpoint, not the source's
    assert measure.train_log(out).read_text() == measure.train_log(source).read_text()
    assert before == {p: p.read_bytes() for p in source.parent.rglob("*") if p.is_file()}
    assert run_benchmark.data_root(LONG, TASK) == run_benchmark.data_root(SHORT, TASK)  # the run's saved data


def test_continuing_a_run_that_is_not_trained_names_the_command_that_trains_it(tmp_path, monkeypatch):
    monkeypatch.setattr(run_benchmark, "HERE", tmp_path)
    with pytest.raises(SystemExit, match=f"--profile {SHORT.name} --policies act --seeds 2"):
        run_benchmark.train(LONG, TASK, "act", 2, tmp_path)
    assert not run_benchmark.run_path(LONG, TASK, "act", 2).exists()


@pytest.mark.parametrize(("field", "value"), [("batch_size", 32), ("steps", SHORT.steps)])
def test_continuing_a_profile_that_differs_in_more_than_steps_or_is_not_shorter_is_refused(
    tmp_path, monkeypatch, field, value
):
    monkeypatch.setattr(run_benchmark, "HERE", tmp_path)
    _trained_short_run()
    with pytest.raises(SystemExit, match=SHORT.name):
        run_benchmark.train(replace(LONG, **{field: value}), TASK, "qil", 1, tmp_path)


def test_continuing_a_learning_rate_schedule_is_refused():
    with pytest.raises(ValueError, match="constant learning rate"):
        replace(LONG, shared_args=(*LONG.shared_args, "--scheduler.type=cosine_annealing_with_warmup"))

"""The cached-evaluation reader behind ring_arrangements.py and pick_coverage.py: which runs it counts, per demo set."""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other


def write_run(root: Path, profile: str, run: str, train: dict, max_reward: list[float]) -> None:
    path = root / "runs" / profile / "RingInsertion-v0" / run / "result.json"
    path.parent.mkdir(parents=True)
    ev = {"max_reward": max_reward, "first_seed": 100_000}
    path.write_text(json.dumps({"train": train, "eval": {"default" if run.startswith("act") else "prior": ev}}))


def test_copied_trainings_count_once_and_other_experts_demos_not_at_all(tmp_path, monkeypatch):
    import ring_arrangements
    from profiles import PROFILES

    monkeypatch.setattr(ring_arrangements, "HERE", tmp_path)
    write_run(tmp_path, "cpu-4k", "qil_seed1", {"wall_s": 1.0}, [0, 2])
    write_run(tmp_path, "cpu-kl10", "qil_seed1", {"wall_s": 1.0}, [0, 2])  # the same training, copied
    write_run(tmp_path, "cpu-4k", "act_seed1", {"wall_s": 2.0}, [2, 0])
    write_run(tmp_path, "cpu-4k-ring-perturbed", "qil_seed1", {"wall_s": 3.0}, [0, 0])
    write_run(tmp_path, "cpu-4k-ring-warp", "qil_seed1", {"wall_s": 3.5}, [0, 0])  # trained on moved layouts too
    write_run(tmp_path, "cpu-4k-ring-sorted", "qil_seed1", {"wall_s": 4.0}, [2, 2])
    write_run(tmp_path, "cpu-100demos-ring", "qil_seed1", {"wall_s": 5.0}, [1, 2])
    write_run(tmp_path, "cpu-4k-ring-corner", "qil_seed1", {"wall_s": 6.0}, [0, 1])  # demo seeds 1171-1200
    write_run(tmp_path, "cpu-4k-ring-spread", "qil_seed1", {"wall_s": 7.0}, [1, 0])  # 30 listed seeds
    runs = ring_arrangements.cached_evaluations(2)
    assert sorted(runs["by colour"]) == [[False, True], [True, False]]
    assert runs["by position"] == [[False, False]]
    assert ring_arrangements.cached_evaluations(2, tuple(range(100))) == {"by colour": [[False, False]]}
    assert ring_arrangements.cached_evaluations(2, tuple(range(1171, 1201))) == {"by colour": [[True, False]]}
    assert sorted(ring_arrangements.cached_evaluations(2, by_profile=True)) == ["cpu-4k", "cpu-4k-ring-sorted"]
    spread = ring_arrangements.cached_evaluations(2, PROFILES["cpu-4k-ring-spread"].demo_layouts)
    assert spread == {"by colour": [[False, True]]}

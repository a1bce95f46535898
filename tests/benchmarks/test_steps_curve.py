"""steps_curve refuses a training seed its profile does not train, before it records or trains anything, and
keeps the rows of the policies it does not run."""

import json
import re
import sys

import pytest
from profiles import PROFILES
from steps_curve import main, merged


def test_a_seed_the_profile_does_not_train_is_refused(monkeypatch):
    seeds = list(PROFILES["cpu-ring-lift"].train_seeds)
    untrained = max(seeds) + 1
    args = ["steps_curve.py", "--profile", "cpu-ring-lift", "--task", "RingInsertion-v0", "--seed", str(untrained)]
    monkeypatch.setattr(sys, "argv", args)
    with pytest.raises(SystemExit, match=re.escape(f"trains seeds {seeds}, not [{untrained}]")):
        main()


def _point(policy: str, variant: str, step: int, pct: float) -> dict:
    return {"policy": policy, "variant": variant, "step": step, "success_pct": pct, "se_pct": 5.0}


def test_a_run_of_one_policy_keeps_the_other_policys_rows_and_replaces_its_own(tmp_path):
    path = tmp_path / "curve.json"
    old = [_point("act", "ensemble", 4000, 50), _point("qil", "ensemble", 4000, 30), _point("qil", "chunks", 4000, 9)]
    path.write_text(json.dumps({"points": old}))
    new = [_point("qil", "ensemble", 8000, 60), _point("qil", "ensemble", 4000, 40)]
    assert merged(path, new) == [old[0], old[2], new[1], new[0]]  # act; qil chunked, then ensembled by step
    assert merged(tmp_path / "none.json", new) == [new[1], new[0]]

"""steps_curve refuses a training seed its profile does not train, before it records or trains anything."""

import re
import sys

import pytest
from profiles import PROFILES
from steps_curve import main


def test_a_seed_the_profile_does_not_train_is_refused(monkeypatch):
    seeds = list(PROFILES["cpu-ring-lift"].train_seeds)
    untrained = max(seeds) + 1
    args = ["steps_curve.py", "--profile", "cpu-ring-lift", "--task", "RingInsertion-v0", "--seed", str(untrained)]
    monkeypatch.setattr(sys, "argv", args)
    with pytest.raises(SystemExit, match=re.escape(f"trains seeds {seeds}, not [{untrained}]")):
        main()

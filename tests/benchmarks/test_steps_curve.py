"""steps_curve refuses a training seed its profile does not train, before it records or trains anything."""

import sys

import pytest
from steps_curve import main


def test_a_seed_the_profile_does_not_train_is_refused(monkeypatch, capsys):
    args = ["steps_curve.py", "--profile", "cpu-ring-lift", "--task", "RingInsertion-v0", "--seed", "7"]
    monkeypatch.setattr(sys, "argv", args)
    with pytest.raises(SystemExit):
        main()
    assert "trains seeds [1, 2], not 7" in capsys.readouterr().err

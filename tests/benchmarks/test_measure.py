"""measure.run_tracked's memory sampling over a process tree, and its LABEL=PATH argument type."""

import argparse
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other

from measure import labelled, run_tracked  # noqa: E402

# A parent that allocates nothing and a child that touches 300 MB for 3 s (longer than the 2 s PSS period).
_CHILD_HOLDS_300MB = """
import subprocess, sys
hold = 'import time; block = bytearray(b"x") * (300 * 2**20); time.sleep(3)'
subprocess.run([sys.executable, "-c", hold], check=True)
"""


def test_run_tracked_counts_a_childs_memory_in_the_tree_but_not_in_the_main_process(tmp_path):
    stats = run_tracked([sys.executable, "-c", _CHILD_HOLDS_300MB], tmp_path / "log.txt")
    assert stats["peak_rss_mb"] > 300
    assert stats["peak_pss_mb"] > 300
    assert stats["peak_main_rss_mb"] < 200  # the parent's interpreter alone
    assert stats["peak_pss_mb"] <= stats["peak_rss_mb"] + 1  # PSS never counts a page more than RSS does


def test_checkpoint_action_type_follows_the_action_length(tmp_path):
    import json

    from measure import checkpoint_action_type

    for dim, expected in ((8, "joint_pos"), (5, "grip_pose")):
        config = {"output_features": {"action": {"type": "ACTION", "shape": [dim]}}}
        (tmp_path / "config.json").write_text(json.dumps(config))
        assert checkpoint_action_type(tmp_path) == expected


def test_checkpoint_offsets_follow_the_environment_state_length(tmp_path):
    import json

    from measure import checkpoint_offsets

    for dim, expected in ((14, (False, False)), (20, (True, False)), (26, (True, True))):
        config = {"input_features": {"observation.environment_state": {"type": "ENV", "shape": [dim]}}}
        (tmp_path / "config.json").write_text(json.dumps(config))
        offsets = checkpoint_offsets(tmp_path, "RingInsertion-v0")
        assert (offsets["object_offsets"], offsets["fine_offsets"]) == expected


def test_labelled_splits_at_the_first_equals_and_refuses_an_item_without_a_label_or_path():
    assert labelled("qil=runs/a=b/pretrained_model") == ("qil", "runs/a=b/pretrained_model")
    for item in ("runs/pretrained_model", "=runs/pretrained_model", "qil="):
        with pytest.raises(argparse.ArgumentTypeError, match="takes LABEL=PATH"):
            labelled(item)

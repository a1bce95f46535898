"""demo_copies.py's shared command line of the copy scripts: an existing output root is refused before any work,
and so is a demos root that is not a dataset."""

import sys

import pytest


def test_an_existing_out_root_is_refused_and_left_as_it_was(tmp_path, monkeypatch):
    from demo_copies import copies_parser, parse_copies_args

    out = tmp_path / "out"
    out.mkdir()
    (out / "kept").write_text("saved")
    parser = copies_parser("doc", "demos", "copies")
    monkeypatch.setattr(sys, "argv", ["x", "--demos", str(tmp_path / "demos"), "--out", str(out), "--copies", "2"])
    with pytest.raises(SystemExit, match="exists: not overwritten"):
        parse_copies_args(parser)
    assert (out / "kept").read_text() == "saved"
    monkeypatch.setattr(sys, "argv", ["x", "--demos", "d", "--out", str(tmp_path / "new")])
    args = parse_copies_args(parser)
    assert (args.copies, args.out) == (4, tmp_path / "new")


def test_a_root_that_is_not_a_dataset_is_refused_without_a_hub_lookup(tmp_path):
    from lerobot_env_panda.episodes import read_episodes

    (tmp_path / "empty").mkdir()
    for root in (tmp_path / "missing", tmp_path / "empty"):
        with pytest.raises(ValueError, match="is not a LeRobotDataset root"):
            read_episodes(root)

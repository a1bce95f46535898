"""fit_error.py's QIL decoder against the policy's own deployed prediction."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))  # the benchmark scripts import each other

from fit_error import QILDecoder, predicted_targets  # noqa: E402
from measure import sample_frames  # noqa: E402


def test_decoding_the_prior_guess_gives_what_predict_action_chunk_deploys(trained_checkpoint, tiny_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/qil_tiny", root=tiny_dataset, delta_timestamps={"action": [t / 10 for t in range(5)]})
    frames = sample_frames(ds, 12)
    decoder = QILDecoder(str(trained_checkpoint), ds, frames)
    deployed = predicted_targets(str(trained_checkpoint), ds, frames, horizon=3)
    assert deployed.shape == (12, 3, 7)
    np.testing.assert_allclose(decoder.targets(decoder.guessed, 3), deployed, atol=1e-5)
    # The equality is not trivial: another code decodes other targets.
    other = decoder.targets((decoder.guessed + 1) % decoder.policy.config.num_codes, 3)
    assert np.abs(other - deployed).max() > 1e-4

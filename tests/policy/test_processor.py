"""The preprocessor names a mismatched observation instead of failing inside the normalizer."""

import pytest
import torch

from tests.conftest import tiny_config


def _stats(dim):
    return {"mean": [0.0] * dim, "std": [2.0] * dim, "min": [-1.0] * dim, "max": [1.0] * dim}


def _processors(tmp_path=None):
    from lerobot.processor import PolicyProcessorPipeline

    from lerobot_policy_qil import make_qil_pre_post_processors

    config = tiny_config(with_image=False)
    stats = {"observation.state": _stats(8), "observation.environment_state": _stats(6), "action": _stats(8)}
    pre, _ = make_qil_pre_post_processors(config, stats)
    if tmp_path is None:
        return pre
    pre.save_pretrained(tmp_path)
    return PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename=f"{pre.name}.json")


@pytest.mark.parametrize("reload", [False, True], ids=["built", "reloaded"])
def test_an_observation_of_another_shape_is_refused_by_name(tmp_path, reload):
    pre = _processors(tmp_path if reload else None)
    good = pre({"observation.state": torch.ones(8), "observation.environment_state": torch.full((6,), 4.0)})
    assert torch.allclose(good["observation.environment_state"], torch.full((1, 6), 2.0))  # (4 - 0) / 2
    expected = r"'observation.environment_state' has per-sample shape \(7,\), but the policy expects \(6,\) \(configure"
    with pytest.raises(ValueError, match=expected):
        pre({"observation.state": torch.ones(8), "observation.environment_state": torch.ones(7)})

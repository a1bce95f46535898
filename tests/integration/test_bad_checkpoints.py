"""Bad checkpoints and mismatched inputs give errors that name the problem (issue: robustness)."""

import json
import shutil

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_policy_qil import QILConfig, QILPolicy
from tests.conftest import tiny_config

pytestmark = pytest.mark.slow


@pytest.fixture
def checkpoint(trained_checkpoint, tmp_path):
    copy = tmp_path / "ckpt"
    shutil.copytree(trained_checkpoint, copy)
    return copy


def test_missing_weights_file_is_named(checkpoint):
    (checkpoint / "model.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match=r"model\.safetensors` is missing"):
        QILPolicy.from_pretrained(checkpoint)


def test_truncated_weights_file_is_named(checkpoint):
    data = (checkpoint / "model.safetensors").read_bytes()
    (checkpoint / "model.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"model\.safetensors` is corrupted or truncated"):
        QILPolicy.from_pretrained(checkpoint)


def test_corrupted_processor_state_is_named(checkpoint):
    state = next(checkpoint.glob("policy_preprocessor_step_*_normalizer_processor.safetensors"))
    state.write_bytes(b"not a safetensors file")
    with pytest.raises(ValueError, match=rf"{state.name}` is corrupted or truncated"):
        QILPolicy.from_pretrained(checkpoint)


def test_missing_processor_file_is_named(checkpoint):
    state = next(checkpoint.glob("policy_postprocessor_step_*_unnormalizer_processor.safetensors"))
    state.unlink()
    with pytest.raises(FileNotFoundError, match=rf"{state.name}` \(named by `policy_postprocessor.json`\) is missing"):
        QILPolicy.from_pretrained(checkpoint)


def test_unreadable_config_is_named(checkpoint):
    (checkpoint / "config.json").write_text("{ truncated")
    with pytest.raises(ValueError, match=r"config\.json` is not readable JSON"):
        QILPolicy.from_pretrained(checkpoint)


def test_checkpoint_of_another_policy_type_is_refused(checkpoint):
    config = json.loads((checkpoint / "config.json").read_text())
    config["type"] = "act"
    (checkpoint / "config.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match=r"holds a 'act' policy, not 'qil'"):
        QILPolicy.from_pretrained(checkpoint)


def test_action_dimension_that_does_not_match_the_checkpoint(checkpoint):
    config = QILConfig.from_pretrained(checkpoint)
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (6,))}
    with pytest.raises(ValueError, match=r"`action` has shape \(6,\) here but \(8,\) in the checkpoint"):
        QILPolicy.from_pretrained(checkpoint, config=config)


def test_weights_of_other_sizes_are_refused(checkpoint, tmp_path):
    other = QILPolicy(tiny_config(dim_model=16, n_heads=2))
    other.save_pretrained(tmp_path / "other")
    shutil.copy(tmp_path / "other" / "model.safetensors", checkpoint / "model.safetensors")
    with pytest.raises(ValueError, match=r"does not fit this QIL architecture"):
        QILPolicy.from_pretrained(checkpoint)


def test_wrong_image_size_at_select_action():
    policy = QILPolicy(tiny_config()).eval()
    obs = {
        "observation.state": torch.zeros(1, 8),
        "observation.environment_state": torch.zeros(1, 6),
        "observation.images.top": torch.zeros(1, 3, 64, 64),
    }
    with pytest.raises(ValueError, match=r"'observation.images.top' has per-sample shape \(3, 64, 64\).*\(3, 32, 32\)"):
        policy.select_action(obs)


def test_missing_observation_at_select_action():
    policy = QILPolicy(tiny_config()).eval()
    with pytest.raises(KeyError, match=r"'observation.images.top' is missing"):
        policy.select_action(
            {"observation.state": torch.zeros(1, 8), "observation.environment_state": torch.zeros(1, 6)}
        )


def test_dataset_without_action_feature():
    config = tiny_config()
    config.output_features = {}
    with pytest.raises(ValueError, match=r"needs an `action` feature"):
        QILPolicy(config)


def test_dataset_without_image_or_environment_state():
    config = tiny_config(with_image=False)
    del config.input_features["observation.environment_state"]
    with pytest.raises(ValueError, match=r"at least one image or the environment state"):
        QILPolicy(config)

"""QILConfig: registration, defaults, and config-time errors for impossible combinations."""

import pytest
from lerobot.configs import PreTrainedConfig
from lerobot.policies.act.configuration_act import ACTConfig

from lerobot_policy_qil import QILConfig, QILPolicy
from tests.conftest import tiny_config


def test_registered_as_qil_and_built_on_act():
    config = QILConfig()
    assert config.type == "qil"
    assert isinstance(config, ACTConfig)
    assert PreTrainedConfig.get_choice_class("qil") is QILConfig


def test_offline_friendly_defaults():
    config = QILConfig()
    assert config.pretrained_backbone_weights is None  # no ImageNet download on a fresh machine
    assert config.num_codes == config.codebook_size


def test_kl_weight_defaults_to_acts_beta():
    # kl_weight=0 measured worse in the benchmark (configuration_qil's docstring); keep ACT's 10.
    assert QILConfig().kl_weight == ACTConfig().kl_weight == 10.0
    assert QILPolicy(tiny_config()).action_encoder.variational


@pytest.mark.parametrize("with_image, weight", [(True, 0.01), (False, 1.0)])
def test_prior_weight_resolves_from_the_observations_unless_given(with_image, weight):
    # 1.0 kept QIL from learning on images, 0.01 cost success on state (configuration_qil's docstring)
    assert QILPolicy(tiny_config(with_image=with_image)).config.prior_weight == weight
    assert QILPolicy(tiny_config(with_image=with_image, prior_weight=0.5)).config.prior_weight == 0.5


def test_fsq_codebook_size_is_product_of_levels():
    assert QILConfig(quantizer="fsq", latent_dim=3, fsq_levels=[4, 5, 6]).num_codes == 120


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"codebook_size": 1}, "`codebook_size` (1) must be >= 2"),
        ({"quantizer": "fsq", "latent_dim": 32, "fsq_levels": [8, 5, 5, 5]}, "`latent_dim` is 32"),
        ({"quantizer": "fsq", "latent_dim": 2, "fsq_levels": [8, 1]}, "`fsq_levels` must be >= 2"),
        ({"n_action_steps": 120, "chunk_size": 100}, "`n_action_steps`"),
        ({"quantizer": "kmeans"}, "`quantizer` must be one of ['vq', 'ema', 'fsq']"),
        ({"latent_source": "zeros"}, "`latent_source` must be one of"),
        ({"style": "language"}, "`style` must be one of"),
        ({"reconstruction_loss": "huber"}, "`reconstruction_loss` must be one of"),
        ({"latent_source": "prior", "prior_weight": 0.0}, "`prior_weight` is 0"),
        ({"quantization_weight": -1.0}, "`quantization_weight` (-1.0) must be a finite number >= 0"),
        ({"kl_weight": float("nan")}, "`kl_weight`"),
        ({"ema_decay": 1.0}, "`ema_decay` (1.0) must be in (0, 1)"),
        ({"use_vae": False}, "`use_vae` must be True"),
        ({"style": "task", "style_dim": 0}, "`style_dim` (0) must be >= 1"),
        ({"tasks": ["a", "a"]}, "`tasks` must not repeat"),
    ],
)
def test_invalid_combinations_fail_at_config_time(fields, message):
    with pytest.raises((ValueError, NotImplementedError)) as error:
        QILConfig(**fields)
    assert message in str(error.value)


def test_near_constant_inputs_are_warned_about(caplog):
    from lerobot_policy_qil import make_qil_pre_post_processors

    config = tiny_config(with_image=False)

    def stats(dim, std, lo, hi):
        return {"mean": [0.0] * dim, "std": [std] * dim, "min": [lo] * dim, "max": [hi] * dim}

    env = stats(6, 0.1, -1.0, 1.0)
    env["std"][4], env["min"][4], env["max"][4] = 1e-8, 0.02483, 0.025  # a resting object's height
    env["std"][5], env["min"][5], env["max"][5] = 0.0, 0.0, 0.0  # exactly constant: harmless
    dataset_stats = {"observation.state": stats(8, 0.1, -1, 1), "observation.environment_state": env}
    dataset_stats["action"] = stats(8, 0.1, -1, 1)
    with caplog.at_level("WARNING"):
        make_qil_pre_post_processors(config, dataset_stats)
    assert "observation.environment_state[4] (std 1.0e-08)" in caplog.text
    assert "environment_state[5]" not in caplog.text and "observation.state[" not in caplog.text

"""QILPolicy on synthetic batches: loss terms, training, latent sources, style, bad input."""

import pytest
import torch

from lerobot_policy_qil import QILPolicy
from lerobot_policy_qil.action_history import StateToAction
from tests.conftest import random_batch, tiny_config

QUANTIZERS = {
    "vq": {"quantizer": "vq"},
    "ema": {"quantizer": "ema"},
    "fsq": {"quantizer": "fsq", "latent_dim": 4, "fsq_levels": [5, 5, 3, 3]},
}


def observation(batch: dict) -> dict:
    return {k: v for k, v in batch.items() if k.startswith("observation")}


@pytest.mark.parametrize("kl_weight", [0.0, 1.0])
def test_forward_reports_every_loss_term(kl_weight):
    policy = QILPolicy(tiny_config(kl_weight=kl_weight)).train()
    loss, info = policy.forward(random_batch(policy.config))
    expected = {
        "reconstruction_loss",
        "quantization_loss",
        "prior_loss",
        "codebook_perplexity",
        "codebook_usage",
    }
    assert expected <= info.keys()
    assert ("kl_loss" in info) == ("mean_code_perplexity" in info) == (kl_weight > 0)
    assert all(isinstance(v, float) for v in info.values())
    config = policy.config
    total = info["reconstruction_loss"] + config.quantization_weight * info["quantization_loss"]
    total += config.prior_weight * info["prior_loss"] + kl_weight * info.get("kl_loss", 0.0)
    assert loss.item() == pytest.approx(total, rel=1e-5)


def test_a_collapsed_encoder_shows_in_the_mean_codes_not_the_sampled_ones():
    torch.manual_seed(0)
    policy = QILPolicy(tiny_config(with_image=False)).train()
    out = policy.action_encoder.latent_output_proj
    torch.nn.init.zeros_(out.weight)
    torch.nn.init.zeros_(out.bias)  # mu = 0 and sigma = 1 for every chunk: the latent ignores the chunk
    _, info = policy.forward(random_batch(policy.config, batch_size=64))
    assert info["kl_loss"] == pytest.approx(0.0, abs=1e-6)
    assert info["codebook_perplexity"] > 2.0  # sampled z_c land on many codes
    assert info["mean_code_perplexity"] == pytest.approx(1.0)


def test_padded_actions_do_not_count_in_the_reconstruction_loss():
    policy = QILPolicy(tiny_config()).eval()
    batch = random_batch(policy.config)
    batch["action_is_pad"][:, 2:] = True
    _, before = policy.forward(batch)
    batch["action"][:, 2:] += 100.0  # garbage where padded; the encoder ignores it too (key padding mask)
    _, after = policy.forward(batch)
    assert after["reconstruction_loss"] == pytest.approx(before["reconstruction_loss"], rel=1e-5)


@pytest.mark.parametrize("kind", QUANTIZERS)
def test_every_quantizer_overfits_a_small_batch(kind):
    torch.manual_seed(0)
    policy = QILPolicy(tiny_config(with_image=False, **QUANTIZERS[kind])).train()
    batch = random_batch(policy.config, batch_size=8)
    optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
    first = None
    for _ in range(150):  # the default kl_weight (10) squeezes the latent: it takes longer than with 0
        loss, info = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        first = first or info["reconstruction_loss"]
    assert info["reconstruction_loss"] < 0.5 * first


def test_recent_actions_history_selects_the_code():
    """Two histories whose encodings are made codebook rows 0 and 1 must decode with codes 0 and 1."""
    policy = QILPolicy(tiny_config(latent_source="recent_actions")).train()
    policy.forward(random_batch(policy.config))  # k-means initialises the codebook on the first batch
    policy.eval()
    obs = observation(random_batch(policy.config, batch_size=1))
    histories = [torch.full((1, 5, 8), value) for value in (-1.0, 1.0)]
    with torch.no_grad():
        encodings = [policy.action_encoder(h).z_c for h in histories]
        policy.quantizer.vq.codebook[0] = encodings[0][0]
        policy.quantizer.vq.codebook[1] = encodings[1][0]
    chunks = []
    for history in histories:
        policy.reset()
        for action in history[0]:
            policy._history.append(action[None])
        recent = policy._recent_actions(obs, batch_size=1)
        torch.testing.assert_close(recent, history)
        assert policy.quantizer(policy.action_encoder(recent).z_c).indices.item() == len(chunks)
        chunks.append(policy.predict_action_chunk(obs))
    assert not torch.allclose(chunks[0], chunks[1])


def test_history_records_executed_actions_and_pads_with_state():
    policy = QILPolicy(tiny_config(n_action_steps=2)).eval()
    obs = observation(random_batch(policy.config, batch_size=3))
    executed = [policy.select_action(obs) for _ in range(3)]  # (3, 8) each
    recent = policy._recent_actions(obs, batch_size=3)  # (3, 5, 8)
    torch.testing.assert_close(recent[:, -3:], torch.stack(executed, dim=1))
    torch.testing.assert_close(recent[:, 0], policy.state_to_action(obs["observation.state"]))
    policy.reset()
    assert torch.equal(
        policy._recent_actions(obs, 3),
        policy.state_to_action(obs["observation.state"])[:, None].expand(-1, 5, -1),
    )


def test_state_is_mapped_into_the_action_normalization():
    config = tiny_config()
    stats = {
        "observation.state": {"mean": torch.full((8,), 1.0), "std": torch.full((8,), 2.0)},
        "action": {"mean": torch.full((8,), -1.0), "std": torch.full((8,), 0.5)},
    }
    mapping = StateToAction.from_stats(config, stats)
    raw = torch.linspace(-2, 2, 8)[None]
    state_norm = (raw - 1.0) / 2.0
    torch.testing.assert_close(mapping(state_norm), (raw + 1.0) / 0.5, atol=1e-5, rtol=1e-5)


def test_actions_that_are_not_joint_targets_pad_the_history_with_the_mean_action():
    from lerobot.configs.types import FeatureType, PolicyFeature

    config = tiny_config(with_image=False, n_action_steps=1)
    config.output_features = {"action": PolicyFeature(FeatureType.ACTION, (5,))}  # a grip pose, say
    stats = {
        "observation.state": {"mean": torch.full((8,), 1.0), "std": torch.full((8,), 2.0)},
        "action": {"mean": torch.full((5,), -1.0), "std": torch.full((5,), 0.5)},
    }
    policy = QILPolicy(config, dataset_stats=stats).eval()
    obs = observation(random_batch(config, batch_size=2))
    assert torch.equal(policy._recent_actions(obs, batch_size=2), torch.zeros(2, 5, 5))
    first = policy.select_action(obs)
    assert first.shape == (2, 5)
    torch.testing.assert_close(policy._recent_actions(obs, batch_size=2)[:, -1], first)


@pytest.mark.parametrize("source", ["recent_actions", "prior"])
def test_select_action_is_finite_in_both_latent_modes(source):
    policy = QILPolicy(tiny_config(latent_source=source)).eval()
    obs = observation(random_batch(policy.config, batch_size=2))
    actions = torch.stack([policy.select_action(obs) for _ in range(7)])
    assert actions.shape == (7, 2, 8) and torch.isfinite(actions).all()


def test_select_action_pops_the_chunk_and_replans_every_n_action_steps():
    policy = QILPolicy(tiny_config(n_action_steps=2, latent_source="prior")).eval()  # prior: chunk = f(obs)
    obs = observation(random_batch(policy.config, batch_size=2))
    chunk = policy.predict_action_chunk(obs)  # (2, 5, 8)
    policy.model.action_head.bias.data += 1.0  # a replan must show: its actions move by 1
    actions = [policy.select_action(obs) for _ in range(3)]
    torch.testing.assert_close(actions[0], chunk[:, 0] + 1)
    torch.testing.assert_close(actions[1], chunk[:, 1] + 1)
    policy.model.action_head.bias.data += 1.0
    assert torch.allclose(actions[2], policy.predict_action_chunk(obs)[:, 0] - 1)  # replanned at step 3


def test_temporal_ensembling_averages_every_steps_chunk_as_acts_ensembler():
    from lerobot.policies.act.modeling_act import ACTTemporalEnsembler

    policy = QILPolicy(tiny_config(n_action_steps=1, temporal_ensemble_coeff=0.01, latent_source="prior")).eval()
    reference = ACTTemporalEnsembler(0.01, policy.config.chunk_size)
    for step in range(3):
        obs = observation(random_batch(policy.config, batch_size=2))
        expected = reference.update(policy.predict_action_chunk(obs))
        torch.testing.assert_close(policy.select_action(obs), expected, msg=f"step {step}")


def test_select_action_switches_a_training_policy_to_eval():
    policy = QILPolicy(tiny_config(dropout=0.5)).train()
    obs = observation(random_batch(policy.config, batch_size=2))
    policy.select_action(obs)
    assert not policy.training and not policy.model.decoder.training


def test_prediction_switches_a_training_policy_to_eval():
    # With dropout and kl_weight > 0, train mode would sample z_c and drop units: chunks would differ.
    policy = QILPolicy(tiny_config(dropout=0.5, latent_source="recent_actions")).train()
    obs = observation(random_batch(policy.config, batch_size=2))
    first = policy.predict_action_chunk(obs)
    assert not policy.training and not policy.action_encoder.training
    torch.testing.assert_close(policy.predict_action_chunk(obs), first)


def test_prior_mode_decodes_the_predicted_code():
    policy = QILPolicy(tiny_config(latent_source="prior")).eval()
    obs = observation(random_batch(policy.config, batch_size=2))
    with torch.no_grad():
        policy.model.prior_head.bias.copy_(torch.arange(8.0) * 100)  # force code 7
        encoder_out, pos = policy.model.encode_observation(obs, policy._images(obs))
        expected = policy.model.decode(encoder_out, pos, policy.quantizer.codes(torch.tensor([7, 7])))
    torch.testing.assert_close(policy.predict_action_chunk(obs), expected)


def test_task_style_learns_one_embedding_per_task():
    policy = QILPolicy(tiny_config(style="task", tasks=["open", "close"])).train()
    batch = random_batch(policy.config, batch_size=2)
    batch["task"] = ["open", "close"]
    _, info = policy.forward(batch)
    assert policy.model.task_embed.num_embeddings == 2 and "reconstruction_loss" in info
    batch["task"] = ["open", "juggle"]
    with pytest.raises(ValueError, match=r"\['juggle'\] unknown to this policy; it was trained on \['open', 'close'\]"):
        policy.forward(batch)


def test_task_style_without_tasks_or_dataset_is_refused():
    with pytest.raises(ValueError, match="needs `tasks`"):
        QILPolicy(tiny_config(style="task"))


def test_latent_style_is_regularised_and_zero_at_inference():
    policy = QILPolicy(tiny_config(style="latent")).train()
    _, info = policy.forward(random_batch(policy.config))
    assert info["style_kl_loss"] > 0
    obs = observation(random_batch(policy.config, batch_size=2))
    assert torch.equal(policy.eval()._style(obs, 2, encoded=None), torch.zeros(2, policy.config.style_dim))


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_batch_fails_before_touching_the_codebook(bad):
    policy = QILPolicy(tiny_config(quantizer="ema")).train()
    policy.forward(random_batch(policy.config))  # initialise the EMA codebook
    codebook = policy.quantizer.codebook.clone()
    batch = random_batch(policy.config, seed=1)
    batch["action"][0, 0, 0] = bad
    with pytest.raises(ValueError, match=r"batch\['action'\] contains NaN or inf"):
        policy.forward(batch)
    torch.testing.assert_close(policy.quantizer.codebook, codebook)


def test_backbone_gets_its_own_learning_rate_group():
    policy = QILPolicy(tiny_config(optimizer_lr_backbone=1e-6))
    groups = policy.get_optim_params()
    n_backbone = sum(p.numel() for p in policy.model.backbone.parameters() if p.requires_grad)
    assert groups[1]["lr"] == 1e-6 and sum(p.numel() for p in groups[1]["params"]) == n_backbone
    assert sum(p.numel() for g in groups for p in g["params"]) == sum(
        p.numel() for p in policy.parameters() if p.requires_grad
    )

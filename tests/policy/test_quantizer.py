"""The chunk quantizer and codebook metrics: gradients, training, metrics on constructed inputs."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_policy_qil.codebook_metrics import codebook_metrics
from lerobot_policy_qil.quantizer import ChunkQuantizer
from tests.conftest import tiny_config

QUANTIZER_FIELDS = {
    "vq": {"quantizer": "vq"},
    "ema": {"quantizer": "ema"},
    "fsq": {"quantizer": "fsq", "latent_dim": 4, "fsq_levels": [5, 5, 3, 3]},
}


@pytest.mark.parametrize("kind", QUANTIZER_FIELDS)
def test_straight_through_gradient_reaches_the_encoder(kind):
    quantizer = ChunkQuantizer(tiny_config(**QUANTIZER_FIELDS[kind])).train()
    z_c = torch.randn(16, quantizer.codebook.shape[1], requires_grad=True)
    out = quantizer(z_c)
    # d(sum z_q)/d z_c is the identity under a straight-through estimator, whatever the code chosen.
    out.z_q.sum().backward()
    assert z_c.grad is not None and torch.count_nonzero(z_c.grad) > 0


@pytest.mark.parametrize("kind", ["vq", "ema"])
def test_quantization_loss_pulls_codes_and_encodings_together(kind):
    torch.manual_seed(0)
    quantizer = ChunkQuantizer(tiny_config(**QUANTIZER_FIELDS[kind])).train()
    encodings = torch.nn.Parameter(torch.randn(64, 8) * 3)
    optimizer = torch.optim.Adam([encodings, *quantizer.parameters()], lr=0.05)
    losses = []
    for _ in range(60):
        loss = quantizer(encodings).loss
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0]


@pytest.mark.parametrize("kind", QUANTIZER_FIELDS)
def test_output_is_a_codebook_entry_and_matches_its_index(kind):
    quantizer = ChunkQuantizer(tiny_config(**QUANTIZER_FIELDS[kind])).eval()
    m = quantizer.codebook.shape[1]
    out = quantizer(torch.randn(32, m))
    torch.testing.assert_close(out.z_q, quantizer.codes(out.indices))
    assert out.indices.min() >= 0 and out.indices.max() < quantizer.num_codes


@settings(max_examples=25, deadline=None)
@given(batch=st.integers(1, 40), scale=st.floats(0.01, 100.0), kind=st.sampled_from(sorted(QUANTIZER_FIELDS)))
def test_any_batch_quantizes_to_codebook_rows(batch, scale, kind):
    torch.manual_seed(batch)
    quantizer = ChunkQuantizer(tiny_config(**QUANTIZER_FIELDS[kind])).eval()
    m = quantizer.codebook.shape[1]
    z_q = quantizer(torch.randn(batch, m) * scale).z_q
    codebook = quantizer.codebook  # read after the call: an EMA codebook is k-means initialised on first use
    assert z_q.shape == (batch, m)
    nearest = torch.cdist(z_q, codebook).argmin(dim=1)  # (B,): each row must be one entry exactly
    torch.testing.assert_close(z_q, codebook[nearest])


def test_metrics_on_collapsed_batch():
    metrics = codebook_metrics(torch.zeros(10, dtype=torch.long), num_codes=8)
    assert metrics["codebook_perplexity"] == pytest.approx(1.0)
    assert metrics["codebook_usage"] == pytest.approx(1 / 8)


def test_metrics_on_uniform_and_skewed_batches():
    uniform = codebook_metrics(torch.arange(8).repeat(3), num_codes=8)
    assert uniform["codebook_perplexity"] == pytest.approx(8.0, rel=1e-5)
    assert uniform["codebook_usage"] == pytest.approx(1.0)
    skewed = codebook_metrics(torch.tensor([0, 0, 0, 1]), num_codes=16)
    entropy = -(0.75 * math.log(0.75) + 0.25 * math.log(0.25))
    assert skewed["codebook_perplexity"] == pytest.approx(math.exp(entropy), rel=1e-5)
    assert skewed["codebook_usage"] == pytest.approx(2 / 16)


@pytest.mark.parametrize("kind", QUANTIZER_FIELDS)
def test_nearest_matches_forward_and_leaves_the_codebook_alone(kind):
    torch.manual_seed(0)
    quantizer = ChunkQuantizer(tiny_config(**QUANTIZER_FIELDS[kind])).train()
    z = torch.randn(32, quantizer.codebook.shape[1])
    quantizer(z)  # the first training forward k-means initialises vq / ema codebooks
    before = quantizer.codebook.clone()
    indices = quantizer.nearest(z * 2)
    torch.testing.assert_close(quantizer.codebook, before)  # an EMA forward in training mode would move it
    assert torch.equal(indices, quantizer.eval()(z * 2).indices)

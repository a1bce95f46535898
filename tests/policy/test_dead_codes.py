"""The "ema" quantizer restarts dead codes: after every input was driven to one region of the latent
space, the codebook recovers full usage once the inputs spread out again."""

import torch

from lerobot_policy_qil.codebook_metrics import codebook_metrics
from lerobot_policy_qil.quantizer import ChunkQuantizer
from tests.conftest import tiny_config


def collapse_then_recover(dead_code_threshold: float) -> tuple[dict, dict]:
    torch.manual_seed(0)
    quantizer = ChunkQuantizer(
        tiny_config(quantizer="ema", codebook_size=8, ema_decay=0.8, dead_code_threshold=dead_code_threshold)
    ).train()
    centers = torch.randn(8, 8) * 5

    def spread() -> torch.Tensor:  # 64 encodings around 8 well separated centres
        return centers[torch.arange(64) % 8] + 0.1 * torch.randn(64, 8)

    quantizer(spread())  # k-means initialisation
    for _ in range(30):  # every input in one place: all codes drift there
        quantizer(torch.full((64, 8), 20.0) + 0.01 * torch.randn(64, 8))
    collapsed = codebook_metrics(quantizer.eval()(spread()).indices, 8)
    quantizer.train()
    for _ in range(30):
        quantizer(spread())
    return collapsed, codebook_metrics(quantizer.eval()(spread()).indices, 8)


def test_dead_codes_are_restarted_and_usage_recovers():
    collapsed, recovered = collapse_then_recover(dead_code_threshold=2.0)
    # Collapsed: the 8 input clusters share at most half of the codes (measured: 4 codes, perplexity 3.4).
    assert collapsed["codebook_usage"] <= 0.5 and collapsed["codebook_perplexity"] < 4.0
    # Recovered: one code per cluster (measured: all 8, perplexity 8.0).
    assert recovered["codebook_usage"] == 1.0 and recovered["codebook_perplexity"] > 7.0


def test_without_restarts_the_codebook_recovers_less():
    _, with_restarts = collapse_then_recover(dead_code_threshold=2.0)
    _, without = collapse_then_recover(dead_code_threshold=0.0)
    # Measured: perplexity 5.1 (7 of 8 codes) without restarts vs 8.0 with them.
    assert without["codebook_perplexity"] < with_restarts["codebook_perplexity"] - 1.0

"""Codebook health metrics logged at every training step.

- perplexity: exp(entropy) of the code histogram of the batch; 1 when every sample uses the same code
  (collapse), `num_codes` when the batch spreads uniformly over the whole codebook.
- usage: fraction of the codebook used by at least one sample of the batch. A batch of B samples can use at
  most min(B, K) codes, so read it against B / K.

With `kl_weight > 0` the policy also logs `mean_code_perplexity`, the perplexity of the codes nearest to the
encoder's means: 1 while the latent carries nothing about the chunk, however spread the sampled codes are.
"""

import torch
from torch import Tensor


def codebook_metrics(indices: Tensor, num_codes: int) -> dict[str, float]:
    """indices: (B,) long code indices in [0, num_codes). Returns plain floats for logging."""
    counts = torch.bincount(indices.flatten(), minlength=num_codes).float()  # (K,)
    probs = counts / counts.sum()
    entropy = -(probs[probs > 0] * probs[probs > 0].log()).sum()
    return {
        "codebook_perplexity": entropy.exp().item(),
        "codebook_usage": (counts > 0).float().mean().item(),
    }

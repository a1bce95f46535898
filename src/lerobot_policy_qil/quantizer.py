"""The chunk quantizer: `z_c` -> `z_q`, one small surface over `vector-quantize-pytorch`.

Three back ends, chosen by `QILConfig.quantizer`:
- "vq": learnable codebook, VQ-VAE losses (van den Oord et al. 2017, https://arxiv.org/abs/1711.00937).
- "ema": EMA codebook with k-means init and dead-code restarts (Razavi et al. 2019, https://arxiv.org/abs/1906.00446).
- "fsq": finite scalar quantization (Mentzer et al. 2023, https://arxiv.org/abs/2309.15505).
"""

from dataclasses import dataclass

import torch
from torch import Tensor, nn
from vector_quantize_pytorch import FSQ, VectorQuantize

from .configuration_qil import QILConfig


@dataclass
class Quantized:
    """Result of quantizing a batch of chunk encodings."""

    z_q: Tensor  # (B, m) quantized latent; carries straight-through gradients to z_c in training
    indices: Tensor  # (B,) long, code index of each row in [0, num_codes)
    loss: Tensor  # () L_Q of Eq. 14 (0 for FSQ)


class ChunkQuantizer(nn.Module):
    """Maps continuous chunk encodings `z_c` (B, m) to their nearest code `z_q` (B, m)."""

    def __init__(self, config: QILConfig):
        super().__init__()
        self.kind = config.quantizer
        self.num_codes = config.num_codes
        if self.kind == "fsq":
            self.fsq = FSQ(levels=list(config.fsq_levels), dim=config.latent_dim)
            return
        learnable = self.kind == "vq"
        self.vq = VectorQuantize(
            dim=config.latent_dim,
            codebook_size=config.codebook_size,
            # The paper's estimator is straight-through (Eq. 9); the library defaults to the rotation trick.
            rotation_trick=False,
            learnable_codebook=learnable,
            ema_update=not learnable,
            decay=config.ema_decay,
            # k-means on the first batch: a randomly initialised learnable codebook collapses to one code
            # (measured: perplexity 1.0 after 400 steps on 16-mode data, ~10 with k-means init).
            kmeans_init=True,
            threshold_ema_dead_code=0 if learnable else config.dead_code_threshold,
            # Learnable codebook: the library's single MSE term, with gradient to both sides, equals half of
            # Eq. 14's two stop-gradient terms, hence weight 2. EMA: only the commitment term is a loss.
            commitment_weight=2.0 if learnable else 1.0,
        )

    def forward(self, z_c: Tensor) -> Quantized:
        """z_c: (B, m) float. Returns the nearest codes, their indices and the quantization loss."""
        if self.kind == "fsq":
            z_q, indices = self.fsq(z_c[:, None])  # the library expects a sequence axis: (B, 1, m)
            return Quantized(z_q[:, 0], indices[:, 0].long(), z_c.new_zeros(()))
        z_q, indices, loss = self.vq(z_c)
        return Quantized(z_q, indices.long(), loss.reshape(()))

    @torch.no_grad()
    def nearest(self, z: Tensor) -> Tensor:
        """z: (B, m) -> (B,) long, the index of each row's nearest code. Unlike `forward`, no gradient, no loss
        and no codebook update (the EMA back end updates in every training-mode forward)."""
        if self.kind == "fsq":
            return self.fsq(z[:, None])[1][:, 0].long()
        return torch.cdist(z, self.codebook).argmin(-1)

    def codes(self, indices: Tensor) -> Tensor:
        """indices: (B,) long -> (B, m) codebook entries."""
        if self.kind == "fsq":
            return self.fsq.indices_to_codes(indices)
        return self.vq.get_output_from_indices(indices)

    @property
    def codebook(self) -> Tensor:
        """(num_codes, m) every code the quantizer can output."""
        return self.codes(torch.arange(self.num_codes, device=self._device))

    @property
    def _device(self) -> torch.device:
        return next(self.buffers()).device

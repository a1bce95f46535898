"""The BERT-like action-chunk encoder q_phi of Eq. 7: an action chunk -> continuous latent `z_c`.

Tokens are [cls, a_1, ..., a_k] with fixed sinusoidal positions; the cls output is projected to `z_c`
(or to mu and log sigma^2 when `kl_weight > 0`, the default), and, for `style="latent"`, to the style latent's mu and
log sigma^2 as well. The transformer layers are LeRobot's ACT encoder layers.
"""

from dataclasses import dataclass

import einops
import torch
from lerobot.policies.act.modeling_act import ACTEncoder, create_sinusoidal_pos_embedding
from torch import Tensor, nn

from .configuration_qil import QILConfig


@dataclass
class EncodedChunk:
    z_c: Tensor  # (B, m) continuous latent to quantize
    mu: Tensor | None  # (B, m) when kl_weight > 0
    log_sigma_x2: Tensor | None  # (B, m) log sigma^2, when kl_weight > 0
    style_mu: Tensor | None  # (B, style_dim) when style == "latent"
    style_log_sigma_x2: Tensor | None  # (B, style_dim) when style == "latent"


def gaussian_kl(mu: Tensor, log_sigma_x2: Tensor) -> Tensor:
    """KL(N(mu, sigma^2) || N(0, I)) summed over the latent dimension, averaged over the batch."""
    return (-0.5 * (1 + log_sigma_x2 - mu.pow(2) - log_sigma_x2.exp())).sum(-1).mean()


def reparameterize(mu: Tensor, log_sigma_x2: Tensor, sample: bool) -> Tensor:
    return mu + log_sigma_x2.div(2).exp() * torch.randn_like(mu) if sample else mu


class ActionChunkEncoder(nn.Module):
    def __init__(self, config: QILConfig):
        super().__init__()
        self.variational = config.kl_weight > 0
        self.latent_dim = config.latent_dim
        self.style_dim = config.style_dim if config.style == "latent" else 0
        self.cls_embed = nn.Embedding(1, config.dim_model)
        self.action_input_proj = nn.Linear(config.action_feature.shape[0], config.dim_model)
        self.encoder = ACTEncoder(config, is_vae_encoder=True)
        n_latent = config.latent_dim * (2 if self.variational else 1) + 2 * self.style_dim
        self.latent_output_proj = nn.Linear(config.dim_model, n_latent)
        self.register_buffer(
            "pos_enc", create_sinusoidal_pos_embedding(1 + config.chunk_size, config.dim_model).unsqueeze(1)
        )  # (S+1, 1, D)

    def forward(self, actions: Tensor, is_pad: Tensor | None = None) -> EncodedChunk:
        """actions: (B, S, A) normalized chunk; is_pad: (B, S) bool, True where the action is padding."""
        batch_size = actions.shape[0]
        cls = einops.repeat(self.cls_embed.weight, "1 d -> 1 b d", b=batch_size)  # (1, B, D)
        tokens = torch.cat([cls, self.action_input_proj(actions).transpose(0, 1)], dim=0)  # (S+1, B, D)
        if is_pad is not None:
            is_pad = torch.cat([is_pad.new_zeros(batch_size, 1), is_pad], dim=1)  # (B, S+1)
        cls_out = self.encoder(tokens, pos_embed=self.pos_enc, key_padding_mask=is_pad)[0]  # (B, D)
        params = self.latent_output_proj(cls_out)  # (B, n_latent)

        m = self.latent_dim
        if self.variational:
            mu, log_sigma_x2 = params[:, :m], params[:, m : 2 * m]
            z_c, rest = reparameterize(mu, log_sigma_x2, self.training), params[:, 2 * m :]
        else:
            mu = log_sigma_x2 = None
            z_c, rest = params[:, :m], params[:, m:]
        style_mu = style_log_sigma_x2 = None
        if self.style_dim:
            style_mu, style_log_sigma_x2 = rest[:, : self.style_dim], rest[:, self.style_dim :]
        return EncodedChunk(z_c, mu, log_sigma_x2, style_mu, style_log_sigma_x2)

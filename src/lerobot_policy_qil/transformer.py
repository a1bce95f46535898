"""QIL's observation encoder and action decoder (the paper's pi_theta, Eq. 10).

Observation tokens [prior, (state), (env_state), (image feature-map pixels)] go through LeRobot's ACT
transformer encoder. The decoder's queries cross-attend over [latent, *encoder outputs], where the latent
token is the projection of [z_q || style] (Eq. 11). Unlike ACT, the latent is not an encoder input: the
observation encoding does not depend on it, so the prior head (on the `prior` token's output) predicts the
code from the observation alone, in the same pass.
"""

import einops
import torch
import torchvision
from lerobot.policies.act.modeling_act import ACTDecoder, ACTEncoder, ACTSinusoidalPositionEmbedding2d
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE
from torch import Tensor, nn
from torchvision.models._utils import IntermediateLayerGetter
from torchvision.ops.misc import FrozenBatchNorm2d

from .configuration_qil import QILConfig


class QILTransformer(nn.Module):
    def __init__(self, config: QILConfig):
        super().__init__()
        self.config = config
        dim = config.dim_model
        if config.image_features:
            backbone = getattr(torchvision.models, config.vision_backbone)(
                replace_stride_with_dilation=[False, False, config.replace_final_stride_with_dilation],
                weights=config.pretrained_backbone_weights,
                norm_layer=FrozenBatchNorm2d,
            )
            self.backbone = IntermediateLayerGetter(backbone, return_layers={"layer4": "feature_map"})
            self.img_feat_input_proj = nn.Conv2d(backbone.fc.in_features, dim, kernel_size=1)
            self.cam_feat_pos_embed = ACTSinusoidalPositionEmbedding2d(dim // 2)
        if config.robot_state_feature:
            self.robot_state_input_proj = nn.Linear(config.robot_state_feature.shape[0], dim)
        if config.env_state_feature:
            self.env_state_input_proj = nn.Linear(config.env_state_feature.shape[0], dim)
        n_1d_tokens = 1 + bool(config.robot_state_feature) + bool(config.env_state_feature)
        self.prior_token = nn.Embedding(1, dim)
        self.feature_pos_embed_1d = nn.Embedding(n_1d_tokens, dim)
        self.encoder = ACTEncoder(config)
        self.prior_head = nn.Linear(dim, config.num_codes)

        style_dim = config.style_dim if config.style != "none" else 0
        if config.style == "task":
            self.task_embed = nn.Embedding(len(config.tasks), config.style_dim)
        self.latent_input_proj = nn.Linear(config.latent_dim + style_dim, dim)
        self.latent_pos_embed = nn.Embedding(1, dim)
        self.decoder = ACTDecoder(config)
        self.decoder_pos_embed = nn.Embedding(config.chunk_size, dim)
        self.action_head = nn.Linear(dim, config.action_feature.shape[0])
        for p in [*self.encoder.parameters(), *self.decoder.parameters()]:
            if p.dim() > 1:
                nn.init.xavier_uniform_(p)  # as ACT's original code

    def encode_observation(self, batch: dict[str, Tensor], images: list[Tensor]) -> tuple[Tensor, Tensor]:
        """Returns the encoder output (S, B, D) and its positional embedding (S, 1, D).

        images: one (B, 3, H, W) tensor per camera; state / env_state: (B, d) when configured.
        """
        batch_size = (images[0] if images else batch[OBS_ENV_STATE]).shape[0]
        tokens = [einops.repeat(self.prior_token.weight, "1 d -> b d", b=batch_size)]  # each (B, D)
        if self.config.robot_state_feature:
            tokens.append(self.robot_state_input_proj(batch[OBS_STATE]))
        if self.config.env_state_feature:
            tokens.append(self.env_state_input_proj(batch[OBS_ENV_STATE]))
        tokens = torch.stack(tokens)  # (n_1d, B, D)
        pos = self.feature_pos_embed_1d.weight.unsqueeze(1)  # (n_1d, 1, D)
        for img in images:
            feature_map = self.backbone(img)["feature_map"]  # (B, C, h, w)
            cam_pos = self.cam_feat_pos_embed(feature_map).to(dtype=feature_map.dtype)  # (1, D, h, w)
            cam_tokens = self.img_feat_input_proj(feature_map)  # (B, D, h, w)
            tokens = torch.cat([tokens, einops.rearrange(cam_tokens, "b d h w -> (h w) b d")])
            pos = torch.cat([pos, einops.rearrange(cam_pos, "1 d h w -> (h w) 1 d")])
        return self.encoder(tokens, pos_embed=pos), pos

    def prior_logits(self, encoder_out: Tensor) -> Tensor:
        """(S, B, D) encoder output -> (B, num_codes) logits of the code index."""
        return self.prior_head(encoder_out[0])

    def style_embedding(self, tasks: list[str]) -> Tensor:
        """Task strings (B,) -> (B, style_dim) learned task embeddings."""
        unknown = sorted(set(tasks) - set(self.config.tasks))
        if unknown:
            raise ValueError(f"task(s) {unknown} unknown to this policy; it was trained on {self.config.tasks}.")
        index = torch.tensor([self.config.tasks.index(t) for t in tasks], device=self.task_embed.weight.device)
        return self.task_embed(index)

    def decode(self, encoder_out: Tensor, encoder_pos: Tensor, latent: Tensor) -> Tensor:
        """latent: (B, m [+ style_dim]) = [z_q || style]. Returns the (B, chunk_size, action_dim) chunk."""
        batch_size = latent.shape[0]
        memory = torch.cat([self.latent_input_proj(latent).unsqueeze(0), encoder_out])  # (1+S, B, D)
        memory_pos = torch.cat([self.latent_pos_embed.weight.unsqueeze(1), encoder_pos])  # (1+S, 1, D)
        queries = encoder_out.new_zeros(self.config.chunk_size, batch_size, self.config.dim_model)
        decoder_out = self.decoder(
            queries,
            memory,
            encoder_pos_embed=memory_pos,
            decoder_pos_embed=self.decoder_pos_embed.weight.unsqueeze(1),
        )  # (chunk, B, D)
        return self.action_head(decoder_out.transpose(0, 1))  # (B, chunk, action_dim)

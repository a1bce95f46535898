"""Quantized Imitation Learning policy (QIL): ACT with a vector-quantized latent.

Training (Algorithm 1, TRAINQIL): the target chunk A is encoded to z_c (Eq. 7), quantized to z_q (Eq. 9),
and decoded with the observation into A_hat (Eq. 10); L = L_R + beta L_KL + gamma L_Q (Eq. 15), plus the
prior head's cross-entropy. Inference takes z_q from the recent executed actions (DEPLOYQIL) or from the
prior head, per `config.latent_source`. Action queue, temporal ensembling and optimizer groups are ACT's.
"""

from pathlib import Path

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.act.modeling_act import ACTPolicy, ACTTemporalEnsembler
from lerobot.utils.constants import ACTION, OBS_STATE
from lerobot.utils.device_utils import resolve_safetensors_device
from safetensors.torch import load_model
from torch import Tensor

from .action_encoder import ActionChunkEncoder, gaussian_kl, reparameterize
from .action_history import ActionHistory, StateToAction
from .checkpoint import check_checkpoint, check_features_match, check_state_dict_keys
from .codebook_metrics import codebook_metrics
from .configuration_qil import QILConfig
from .input_checks import check_finite, check_observation
from .quantizer import ChunkQuantizer
from .transformer import QILTransformer

TASK = "task"


class QILPolicy(ACTPolicy):
    """QIL policy. Reuses `ACTPolicy`'s action queue, temporal ensembler and `get_optim_params`."""

    config_class = QILConfig
    name = "qil"

    def __init__(self, config: QILConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        # Skip ACTPolicy.__init__ (it builds ACT's Gaussian-latent model); keep PreTrainedPolicy's.
        super(ACTPolicy, self).__init__(config)
        config.validate_features()
        if config.style == "task" and not config.tasks:
            if dataset_meta is None:
                raise ValueError("`style='task'` needs `tasks` (the task strings) or a dataset to read them from.")
            config.tasks = [str(t) for t in dataset_meta.tasks.index]
        self.config = config
        # Module names mirror ACT's `model.backbone` so ACTPolicy.get_optim_params finds the backbone.
        self.model = QILTransformer(config)
        self.action_encoder = ActionChunkEncoder(config)
        self.quantizer = ChunkQuantizer(config)
        self.state_to_action = StateToAction.from_stats(config, dataset_stats)
        if config.temporal_ensemble_coeff is not None:
            self.temporal_ensembler = ACTTemporalEnsembler(config.temporal_ensemble_coeff, config.chunk_size)
        self._history = ActionHistory(config.chunk_size)
        self.reset()

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path, *, config: QILConfig | None = None, **kwargs) -> "QILPolicy":
        """LeRobot's loader, after checking a local checkpoint's files and that its features fit `config`."""
        directory = Path(pretrained_name_or_path)
        if directory.is_dir():
            check_checkpoint(directory)
            if config is not None:
                check_features_match(directory, config)
        return super().from_pretrained(pretrained_name_or_path, config=config, **kwargs)

    @classmethod
    def _load_as_safetensor(cls, model, model_file: str, map_location: str, strict: bool):
        """Load every weight; a key missing from the file must not silently stay randomly initialised."""
        try:
            device = resolve_safetensors_device(map_location)
            missing, unexpected = load_model(model, model_file, strict=False, device=device)
        except RuntimeError as e:  # size mismatches raise even with strict=False
            raise ValueError(f"`{model_file}` does not fit this QIL architecture: {e}") from e
        check_state_dict_keys(missing, unexpected, model_file)
        return model

    def reset(self):
        """Call whenever the environment is reset: clears the action queue and the action history."""
        super().reset()
        self._history.reset()

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor]) -> Tensor:
        """One action per call (B, action_dim); a new chunk is predicted when ACT's queue runs empty.

        ACT's queue and temporal ensembling, without ACT's unconditional `eval()` on every control step:
        walking the modules took most of a queue pop's time (0.25 of 0.30 ms here).
        """
        if self.training:
            self.eval()
        if self.config.temporal_ensemble_coeff is not None:
            action = self.temporal_ensembler.update(self.predict_action_chunk(batch))
        else:
            if not self._action_queue:
                chunk = self.predict_action_chunk(batch)[:, : self.config.n_action_steps]  # (B, n, A)
                self._action_queue.extend(chunk.transpose(0, 1))
            action = self._action_queue.popleft()
        self._history.append(action)
        return action

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor]) -> Tensor:
        """Predict a (B, chunk_size, action_dim) chunk from normalized observations."""
        if self.training:  # eval() walks every submodule: ~15% of a chunk's time on CPU if done each call
            self.eval()
        check_observation(batch, self.config)
        check_finite(batch)
        encoder_out, encoder_pos = self.model.encode_observation(batch, self._images(batch))
        if self.config.latent_source == "prior":
            z_q = self.quantizer.codes(self.model.prior_logits(encoder_out).argmax(-1))
        else:
            recent = self._recent_actions(batch, encoder_out.shape[1])  # (B, chunk, A)
            z_q = self.quantizer(self.action_encoder(recent).z_c).z_q
        latent = torch.cat([z_q, self._style(batch, z_q.shape[0], encoded=None)], dim=-1)
        return self.model.decode(encoder_out, encoder_pos, latent)

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Training / validation loss on a batch of normalized data.

        batch: `action` (B, chunk_size, action_dim), `action_is_pad` (B, chunk_size) bool, images
        (B, 3, H, W) per camera and/or `observation.environment_state` (B, env_dim), optionally
        `observation.state` (B, state_dim) and, for `style="task"`, `task` (B,) strings.
        """
        check_observation(batch, self.config)
        check_finite(batch)
        actions, is_pad = batch[ACTION], batch["action_is_pad"]
        encoded = self.action_encoder(actions, is_pad)
        quantized = self.quantizer(encoded.z_c)  # z_q: (B, m)
        encoder_out, encoder_pos = self.model.encode_observation(batch, self._images(batch))
        latent = torch.cat([quantized.z_q, self._style(batch, actions.shape[0], encoded)], dim=-1)
        actions_hat = self.model.decode(encoder_out, encoder_pos, latent)  # (B, chunk, A)

        valid = ~is_pad.unsqueeze(-1)  # (B, chunk, 1)
        err = (actions_hat - actions).abs() if self.config.reconstruction_loss == "l1" else (actions_hat - actions) ** 2
        reconstruction = (err * valid).sum() / (valid.sum() * err.shape[-1]).clamp_min(1)
        prior = F.cross_entropy(self.model.prior_logits(encoder_out), quantized.indices.detach())
        loss = reconstruction + self.config.quantization_weight * quantized.loss + self.config.prior_weight * prior
        loss_dict = {
            "reconstruction_loss": reconstruction.item(),
            "quantization_loss": quantized.loss.item(),
            "prior_loss": prior.item(),
            **codebook_metrics(quantized.indices, self.config.num_codes),
        }
        if encoded.mu is not None:
            kl = gaussian_kl(encoded.mu, encoded.log_sigma_x2)
            loss = loss + self.config.kl_weight * kl
            loss_dict["kl_loss"] = kl.item()
            # The codes above come from sampled z_c, so their perplexity stays high even when the encoder
            # ignores the chunk (mu = 0, sigma = 1: posterior collapse); the codes of the means show it.
            means = codebook_metrics(self.quantizer.nearest(encoded.mu), self.config.num_codes)
            loss_dict["mean_code_perplexity"] = means["codebook_perplexity"]
        if encoded.style_mu is not None:
            style_kl = gaussian_kl(encoded.style_mu, encoded.style_log_sigma_x2)
            loss = loss + self.config.style_kl_weight * style_kl
            loss_dict["style_kl_loss"] = style_kl.item()
        return loss, loss_dict

    def _images(self, batch: dict[str, Tensor]) -> list[Tensor]:
        """One (B, 3, H, W) tensor per configured camera, in config order."""
        return [batch[key] for key in self.config.image_features]

    def _recent_actions(self, batch: dict[str, Tensor], batch_size: int) -> Tensor:
        """(B, chunk_size, A): executed actions, padded with the current joint state at episode start."""
        action_dim = self.config.action_feature.shape[0]
        state = self.config.robot_state_feature
        if state is not None and state.shape[0] == action_dim:
            pad = self.state_to_action(batch[OBS_STATE])
        else:  # no joint state to pad with: the dataset's mean action (0 after normalization)
            pad = self.state_to_action.shift.new_zeros(batch_size, action_dim)
        return self._history.chunk(pad)

    def _style(self, batch: dict, batch_size: int, encoded) -> Tensor:
        """(B, style_dim) style variable, or (B, 0) without style."""
        device = self.state_to_action.scale.device
        if self.config.style == "task":
            tasks = batch.get(TASK)
            if tasks is None:
                raise ValueError("`style='task'` needs the `task` string of every sample in the batch.")
            return self.model.style_embedding([tasks] * batch_size if isinstance(tasks, str) else list(tasks))
        if self.config.style == "latent":
            if encoded is not None:
                return reparameterize(encoded.style_mu, encoded.style_log_sigma_x2, self.training)
            return torch.zeros(batch_size, self.config.style_dim, device=device)  # the prior's mean
        return torch.zeros(batch_size, 0, device=device)

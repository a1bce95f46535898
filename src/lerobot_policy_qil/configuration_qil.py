"""Configuration of the Quantized Imitation Learning (QIL) policy.

QIL is ACT with the CVAE's Gaussian latent replaced by a vector-quantized codebook. Every ACT field
(backbone, transformer sizes, chunking, optimizer preset, validation) is inherited from LeRobot's
`ACTConfig`; this class adds the quantizer, the latent source used at inference and the style variable.
"""

import math
from dataclasses import dataclass, field

from lerobot.configs import PreTrainedConfig
from lerobot.configs.types import NormalizationMode
from lerobot.policies.act.configuration_act import ACTConfig

QUANTIZERS = ("vq", "ema", "fsq")
LATENT_SOURCES = ("recent_actions", "prior")
STYLES = ("none", "task", "latent")
RECONSTRUCTION_LOSSES = ("l1", "l2")


def _check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"`{name}` must be one of {list(allowed)}, got {value!r}.")


@PreTrainedConfig.register_subclass("qil")
@dataclass
class QILConfig(ACTConfig):
    """Configuration class for the QIL policy (Quantized Imitation Learning).

    All of `ACTConfig`'s fields keep their meaning (see its docstring): `chunk_size`, `n_action_steps`,
    `dim_model`, `n_encoder_layers`, `n_decoder_layers`, `n_vae_encoder_layers` (here: the layers of the
    BERT-like action-chunk encoder), `latent_dim` (here: m, the dimension of `z_c` and of every codebook
    entry), `kl_weight`, `temporal_ensemble_coeff`, `optimizer_*` and so on. The total training loss is the
    paper's Eq. 15 plus the prior and style terms:

        L = L_R + kl_weight * L_KL + quantization_weight * L_Q + prior_weight * L_prior
            + style_kl_weight * L_style

    Args:
        quantizer: How `z_c` is discretised.
            - "vq": learnable codebook trained by gradient with the codebook + commitment terms of the
              paper's Eq. 14 and a straight-through gradient (Eq. 9).
            - "ema": codebook updated by exponential moving averages of the assigned encodings (VQ-VAE-2),
              k-means initialised on the first batch, with dead codes restarted from the batch. Only the
              commitment term reaches the encoder.
            - "fsq": finite scalar quantization (Mentzer et al. 2023): each latent dimension is bounded and
              rounded to `fsq_levels[i]` values; there is no codebook to learn and L_Q is 0.
        codebook_size: K, the number of codebook entries for "vq" and "ema". Ignored by "fsq", whose
            implicit codebook has prod(`fsq_levels`) entries.
        fsq_levels: Number of levels per latent dimension for "fsq"; its length must equal `latent_dim`.
        ema_decay: EMA decay of the codebook statistics for "ema" (higher = slower, smoother updates).
        dead_code_threshold: For "ema", a code whose EMA assignment count falls below this value is
            re-initialised from an encoding of the current batch.
        quantization_weight: gamma in Eq. 15, the weight of L_Q (Eq. 14).
        kl_weight: beta in Eq. 15 (ACT's default, 10). > 0 makes the encoder output mu and log sigma, samples
            `z_c` with the reparameterisation trick, regularises it toward N(0, I) (Eq. 13) and then
            quantizes. 0 (the paper calls the term optional) turns L_KL off and the encoder outputs `z_c`
            directly; measured worse (see "Defaults" below).
        reconstruction_loss: "l1" (ACT's choice) or "l2" (the paper's Eq. 12), averaged over the
            non-padded actions of the chunk.
        latent_source: Where `z_q` comes from at inference. Both are trained in every run, so one checkpoint
            supports both and the field can be overridden at eval (`--policy.latent_source=recent_actions`).
            - "prior" (the default): a categorical head on the observation encoder predicts the code index;
              it is trained with cross-entropy on the (detached) index of the target chunk's code.
            - "recent_actions": the paper's DEPLOYQIL (Algorithm 1): the policy keeps the last `chunk_size`
              executed actions, encodes and quantizes them, and decodes the next chunk. At the start of an
              episode the missing history is padded with the current joint state.
        prior_weight: Weight of the prior head's cross-entropy loss; None (the default) resolves it from the
            features when the policy is built: 0.01 with image features, 1.0 without. Must be > 0 when
            `latent_source="prior"`. The head's own parameters get only this loss, so under Adam they learn
            at the same rate whatever the weight; the weight sets how hard the loss pulls the shared
            observation encoder toward predicting the code. With images (benchmark profile `cpu-pixels`,
            ResNet18 from scratch) 1.0 kept QIL from learning at all (BoxLid 0%, ACT 42%), 0.01 learned
            (`cpu-pixels-prior-weight`, 56%). On the state model 1.0 did better: `make demo`'s configuration
            stacked 72, 56, 86% at 1.0 and 56, 40, 58% at 0.01 over training seeds 1000, 2, 3 (README,
            "`prior_weight` on the state model").
        style: Optional style variable appended to `z_q` before decoding (Eq. 11).
            - "none": no style variable.
            - "task": a learned embedding of the dataset's task string, so one policy trains on several
              tasks. The vocabulary is `tasks`.
            - "latent": a continuous Gaussian style latent of size `style_dim`, produced by the action
              encoder beside `z_c`, regularised toward N(0, I) with `style_kl_weight`; its mean (0) is used
              at inference.
        style_dim: Size of the style embedding / style latent.
        style_kl_weight: Weight of the style latent's KL term (only for `style="latent"`).
        tasks: Task strings known to `style="task"`, in embedding order. Left empty, it is filled from the
            training dataset's metadata when the policy is built, then saved with the checkpoint.

    Defaults that depart from `ACTConfig`: `pretrained_backbone_weights` is None so a fresh offline machine
    can train (ImageNet weights are a download). To use them where torchvision has them cached, pass
    `--policy.pretrained_backbone_weights=ResNet18_Weights.IMAGENET1K_V1`. `normalization_mapping` adds `"ENV":
    MEAN_STD`: ACT's mapping has no ENV entry, so LeRobot feeds `observation.environment_state` raw (object
    positions in metres with a spread of a few cm), and centimetre differences barely move the input.

    `kl_weight` keeps ACT's 10 (Eq. 15's beta). With 0, the latent carried so much of the target chunk that
    the decoder leaned on it, and deployment (the past chunk's code or the prior's guess) cost success:
    on the benchmark's StackCubes with 100 demos QIL reached 74% (recent_actions) / 82% (prior) with 0 and
    94% / 94% with 10 (ACT 96%); on RingInsertion with 30 demos 0% with 0 and 20% with 10 (ACT 20%).
    On those scripted (single-mode) demos 10 collapses the latent, as it does ACT's: KL ~0.001 nats, every
    chunk's mean maps to one code (RingInsertion, `benchmarks/fit_error.py --recorded-code`), so both
    latent sources mostly give that code; watch `mean_code_perplexity` on your own data.

    `latent_source` defaults to "prior", not the paper's "recent_actions": on the `cpu` benchmark the two
    succeed equally from the same checkpoints (BoxLid 100 / 100%, StackCubes 84 / 84%, RingInsertion 19 /
    18% over three seeds), and "prior" skips the transformer pass over the action history, so a chunk costs
    0.82x ACT's against 1.57x (`benchmarks/policy_cost.py`, state model). Prefer "recent_actions" where
    `prior_loss` stays near ln(K): the observation does not tell which code to use.
    """

    pretrained_backbone_weights: str | None = None
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

    # Quantizer.
    quantizer: str = "vq"
    codebook_size: int = 32
    fsq_levels: list[int] = field(default_factory=lambda: [8, 5, 5, 5])
    ema_decay: float = 0.99
    dead_code_threshold: float = 2.0
    quantization_weight: float = 1.0

    # Losses.
    reconstruction_loss: str = "l1"

    # Inference latent.
    latent_source: str = "prior"
    prior_weight: float | None = None

    # Style variable (Eq. 11).
    style: str = "none"
    style_dim: int = 8
    style_kl_weight: float = 10.0
    tasks: list[str] = field(default_factory=list)

    def __post_init__(self):
        super().__post_init__()
        _check_choice("quantizer", self.quantizer, QUANTIZERS)
        _check_choice("latent_source", self.latent_source, LATENT_SOURCES)
        _check_choice("style", self.style, STYLES)
        _check_choice("reconstruction_loss", self.reconstruction_loss, RECONSTRUCTION_LOSSES)
        if not self.use_vae:
            raise ValueError(
                "`use_vae` must be True for QIL: the action-chunk encoder is what produces `z_q`. "
                "For a latent-free ACT use `--policy.type=act --policy.use_vae=false`."
            )
        if self.quantizer == "fsq":
            if len(self.fsq_levels) != self.latent_dim:
                raise ValueError(
                    f"`fsq_levels` has {len(self.fsq_levels)} entries but `latent_dim` is {self.latent_dim}: "
                    f"FSQ rounds each latent dimension, so set `latent_dim` to {len(self.fsq_levels)} "
                    "or give one level per dimension."
                )
            if min(self.fsq_levels) < 2:
                raise ValueError(f"every entry of `fsq_levels` must be >= 2, got {self.fsq_levels}.")
        elif self.codebook_size < 2:
            raise ValueError(f"`codebook_size` ({self.codebook_size}) must be >= 2.")
        if not 0.0 < self.ema_decay < 1.0:
            raise ValueError(f"`ema_decay` ({self.ema_decay}) must be in (0, 1).")
        for name in (
            "quantization_weight",
            "kl_weight",
            "prior_weight",
            "style_kl_weight",
            "dead_code_threshold",
        ):
            value = getattr(self, name)
            if value is None and name == "prior_weight":  # resolved in validate_features
                continue
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"`{name}` ({value}) must be a finite number >= 0.")
        if self.latent_source == "prior" and self.prior_weight == 0:
            raise ValueError(
                "`latent_source='prior'` needs a trained prior head, but `prior_weight` is 0. "
                "Set `prior_weight` > 0 or use `latent_source='recent_actions'`."
            )
        if self.style != "none" and self.style_dim < 1:
            raise ValueError(f"`style_dim` ({self.style_dim}) must be >= 1 when `style={self.style!r}`.")
        if len(set(self.tasks)) != len(self.tasks):
            raise ValueError(f"`tasks` must not repeat a task string, got {self.tasks}.")

    def validate_features(self) -> None:
        if self.action_feature is None:
            raise ValueError("QIL needs an `action` feature in the dataset (or env) to predict; none was found.")
        super().validate_features()
        if self.prior_weight is None:  # the measured better weight per observation type (docstring)
            self.prior_weight = 0.01 if self.image_features else 1.0

    @property
    def num_codes(self) -> int:
        """Number of discrete codes: K for "vq"/"ema", prod(`fsq_levels`) for "fsq"."""
        return math.prod(self.fsq_levels) if self.quantizer == "fsq" else self.codebook_size

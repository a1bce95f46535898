"""Pre/post-processing for QIL: LeRobot's default pipeline (rename, batch, shape check, device, normalize /
unnormalize).

The policy itself works in normalized space, including its history of executed actions.
"""

import logging
from dataclasses import dataclass, field
from typing import Any

import torch
from lerobot.configs.types import FeatureType, NormalizationMode
from lerobot.processor import ObservationProcessorStep, PolicyAction, PolicyProcessorPipeline, ProcessorStepRegistry
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

from .configuration_qil import QILConfig
from .input_checks import check_shapes

logger = logging.getLogger(__name__)
NEAR_CONSTANT_STD = 1e-5


def make_qil_pre_post_processors(
    config: QILConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Return the (preprocessor, postprocessor) pair that LeRobot's factory saves beside the checkpoint."""
    if dataset_stats is not None:
        warn_near_constant_features(config, dataset_stats)
    s = make_default_policy_processor_steps(config, dataset_stats, normalizer_device=config.device)
    shapes = {key: list(feature.shape) for key, feature in config.input_features.items()}
    return make_policy_processor_pipelines(
        input_steps=[s.rename_observations, s.add_batch_dim, ObservationShapeCheck(shapes), s.to_device, s.normalize],
        output_steps=[s.unnormalize, s.to_cpu],
    )


@dataclass
@ProcessorStepRegistry.register(name="qil_observation_shape_check")
class ObservationShapeCheck(ObservationProcessorStep):
    """Refuse an observation whose per-sample shape differs from the training dataset's, naming the key.

    Without it a mismatch (an environment configured differently from the recording) surfaces in the
    normalizer as a bare broadcasting error between two tensor sizes.
    """

    shapes: dict[str, list[int]] = field(default_factory=dict)

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        advice = (
            "(configure the environment as the training dataset was recorded: the same obs_type, cameras and "
            "resolution, and object_offsets)."
        )
        check_shapes(observation, self.shapes, advice)
        return observation

    def get_config(self) -> dict[str, Any]:
        return {"shapes": self.shapes}

    def transform_features(self, features):
        return features


def warn_near_constant_features(config: QILConfig, dataset_stats: dict[str, dict[str, Any]]) -> list[str]:
    """Warn about mean/std-normalized inputs whose dims vary, but by almost nothing, over the dataset.

    Normalization divides by std + 1e-8: a dim that is constant up to simulator jitter (a resting
    object's height) turns the slightest difference at deployment into inputs of thousands. A dim that
    is exactly constant is harmless (it normalizes to 0). Returns the warnings.
    """
    found = []
    for key, feature in config.input_features.items():
        mode = config.normalization_mapping.get(feature.type.value)
        if feature.type is FeatureType.VISUAL or mode is not NormalizationMode.MEAN_STD or key not in dataset_stats:
            continue
        stats = {k: torch.as_tensor(dataset_stats[key][k], dtype=torch.float64) for k in ("std", "min", "max")}
        jitter = (stats["std"] < NEAR_CONSTANT_STD) & (stats["max"] > stats["min"])
        for dim in jitter.nonzero().flatten().tolist():
            found.append(f"{key}[{dim}] (std {stats['std'][dim].item():.1e})")
    if found:
        logger.warning(
            "Near-constant inputs: %s. Mean/std normalization will amplify tiny deviations from the dataset into "
            "huge values; drop these dims from the observation or give them a real spread.",
            ", ".join(found),
        )
    return found

"""Pre/post-processing for QIL: LeRobot's default pipeline (rename, batch, device, normalize / unnormalize).

The policy itself works in normalized space, including its history of executed actions.
"""

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from .configuration_qil import QILConfig


def make_qil_pre_post_processors(
    config: QILConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Return the (preprocessor, postprocessor) pair that LeRobot's factory saves beside the checkpoint."""
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)

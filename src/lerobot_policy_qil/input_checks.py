"""Validation of what reaches the policy: a clear error at the boundary instead of garbage or a crash
deep in the network (a NaN would also corrupt an EMA codebook for good)."""

import torch
from torch import Tensor

from .configuration_qil import QILConfig


def check_finite(batch: dict[str, Tensor]) -> None:
    for key, value in batch.items():
        if isinstance(value, Tensor) and value.is_floating_point() and not torch.isfinite(value).all():
            raise ValueError(f"batch[{key!r}] contains NaN or inf values; refusing to update or run the policy.")


def check_observation(batch: dict[str, Tensor], config: QILConfig) -> None:
    """Every input feature of the config is present with its per-sample shape, e.g. (3, H, W) images."""
    for key, feature in config.input_features.items():
        if key not in batch:
            known = sorted(config.input_features)
            raise KeyError(f"observation {key!r} is missing; the policy was trained on {known}.")
        shape = tuple(batch[key].shape[1:])
        if shape != tuple(feature.shape):
            raise ValueError(
                f"observation {key!r} has per-sample shape {shape}, but the policy expects {tuple(feature.shape)}"
                " (batch dimension first)."
            )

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
    for key in config.input_features:
        if key not in batch:
            known = sorted(config.input_features)
            raise KeyError(f"observation {key!r} is missing; the policy was trained on {known}.")
    shapes = {key: feature.shape for key, feature in config.input_features.items()}
    check_shapes(batch, shapes, advice="(batch dimension first).")


def check_shapes(batch: dict[str, Tensor], shapes: dict[str, tuple[int, ...]], advice: str) -> None:
    """Every key of ``shapes`` present in ``batch`` has that per-sample shape; ``advice`` ends the error."""
    for key, expected in shapes.items():
        if key in batch and tuple(batch[key].shape[1:]) != tuple(expected):
            raise ValueError(
                f"observation {key!r} has per-sample shape {tuple(batch[key].shape[1:])}, but the policy expects "
                f"{tuple(expected)} {advice}"
            )

"""The executed-action history behind `latent_source="recent_actions"` (the paper's DEPLOYQIL).

The policy sees normalized observations and emits normalized actions (LeRobot's processors do the
(un)normalization), so the history is kept in normalized action space, exactly what the action encoder was
trained on. Padding at episode start uses the current joint state, which must first be moved from the
state's normalization into the action's: `StateToAction` holds that affine map, computed from the dataset
statistics when the policy is built and saved with the weights.
"""

import logging

import torch
from lerobot.configs import NormalizationMode
from torch import Tensor, nn

_RANGE_STATS = {
    NormalizationMode.MIN_MAX: ("min", "max"),
    NormalizationMode.QUANTILES: ("q01", "q99"),
    NormalizationMode.QUANTILE10: ("q10", "q90"),
}


def _affine(mode: NormalizationMode, stats: dict | None, dim: int) -> tuple[Tensor, Tensor]:
    """LeRobot's normalization of one feature written as x_norm = x * scale + shift."""
    stats = {k: torch.as_tensor(v, dtype=torch.float32).flatten() for k, v in (stats or {}).items()}
    eps = 1e-8
    if mode == NormalizationMode.MEAN_STD and {"mean", "std"} <= stats.keys():
        return 1 / (stats["std"] + eps), -stats["mean"] / (stats["std"] + eps)
    low, high = _RANGE_STATS.get(mode, (None, None))
    if low in stats and high in stats:
        span = (stats[high] - stats[low]).clamp_min(eps)
        return 2 / span, -1 - 2 * stats[low] / span
    return torch.ones(dim), torch.zeros(dim)


class StateToAction(nn.Module):
    """Maps a normalized joint state (B, d) to the normalized action space (B, d).

    Identity (with a warning) when the dataset statistics are unknown; a checkpoint restores the saved map.
    """

    def __init__(self, dim: int, state_norm: tuple[Tensor, Tensor], action_norm: tuple[Tensor, Tensor]):
        super().__init__()
        (s_scale, s_shift), (a_scale, a_shift) = state_norm, action_norm
        # a_norm = ((s_norm - s_shift) / s_scale) * a_scale + a_shift
        self.register_buffer("scale", (a_scale / s_scale).reshape(dim))
        self.register_buffer("shift", (a_shift - s_shift * a_scale / s_scale).reshape(dim))

    @classmethod
    def from_stats(cls, config, dataset_stats: dict | None) -> "StateToAction":
        dim = config.action_feature.shape[0]
        modes = config.normalization_mapping
        stats = dataset_stats or {}
        if not dataset_stats:
            logging.debug("No dataset stats: history padding assumes state and action share a normalization.")
        state_stats = stats.get("observation.state")
        if config.robot_state_feature is None or config.robot_state_feature.shape[0] != dim:
            state_stats = None  # actions that are not joint targets (a pose, say): the map goes unused
        state = _affine(NormalizationMode(modes["STATE"]), state_stats, dim)
        action = _affine(NormalizationMode(modes["ACTION"]), stats.get("action"), dim)
        return cls(dim, state, action)

    def forward(self, state: Tensor) -> Tensor:
        return state * self.scale + self.shift


class ActionHistory:
    """The last `length` executed (normalized) actions of each environment in the batch."""

    def __init__(self, length: int):
        self.length = length
        self.reset()

    def reset(self) -> None:
        self._actions: Tensor | None = None  # (B, n <= length, A)

    def append(self, action: Tensor) -> None:
        """action: (B, A), the action just handed to the environments."""
        if self._actions is None or self._actions.shape[0] != action.shape[0]:
            self._actions = action[:, None]
        else:
            self._actions = torch.cat([self._actions, action[:, None]], dim=1)[:, -self.length :]

    def chunk(self, pad: Tensor) -> Tensor:
        """pad: (B, A), fills the steps before the episode started. Returns (B, length, A), oldest first."""
        have = 0 if self._actions is None or self._actions.shape[0] != pad.shape[0] else self._actions.shape[1]
        padding = pad[:, None].expand(-1, self.length - have, -1)
        return padding if have == 0 else torch.cat([padding, self._actions], dim=1)

"""seed_ensemble.py: several checkpoints as one policy, their actions averaged."""

from importlib import import_module

import torch


class Offset:
    """A member whose action is its observation plus a constant."""

    def __init__(self, value: float):
        self.value, self.resets = value, 0

    def reset(self) -> None:
        self.resets += 1

    def select_action(self, batch: dict) -> torch.Tensor:
        return batch["x"] + self.value


def test_the_ensemble_averages_each_members_processed_actions_and_resets_them_all():
    ensemble = import_module("seed_ensemble")
    a, b = Offset(1.0), Offset(3.0)
    shift = lambda batch: {**batch, "x": batch["x"] + 1}  # noqa: E731
    mean = ensemble.MeanPolicy([(a, shift, lambda x: 2 * x), (b, lambda batch: batch, lambda x: x)])
    batch = {"x": torch.zeros(1, 2)}
    # a: (0 + 1 + 1) * 2 = 4, through its own processors; b: 0 + 3 = 3
    torch.testing.assert_close(mean.select_action(batch), torch.full((1, 2), 3.5))
    assert torch.equal(batch["x"], torch.zeros(1, 2))  # one member's preprocessing reaches no other
    mean.reset()
    assert a.resets == b.resets == 1


def test_averaging_ensembled_actions_is_ensembling_the_averaged_chunks():
    """What lets the ensemble run each member's own temporal ensembler."""
    from lerobot.policies.act.modeling_act import ACTTemporalEnsembler

    g = torch.Generator().manual_seed(0)
    first, second, together = (ACTTemporalEnsembler(0.01, 5) for _ in range(3))
    for _ in range(7):
        a, b = torch.randn(1, 5, 3, generator=g), torch.randn(1, 5, 3, generator=g)
        torch.testing.assert_close((first.update(a) + second.update(b)) / 2, together.update((a + b) / 2))

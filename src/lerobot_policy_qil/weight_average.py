"""An exponential moving average of the policy's weights, swapped in while the policy is in eval mode.

The average lives in buffers beside the weights, so `save_pretrained`, `from_pretrained` and
lerobot-train's `--resume` carry it with no extra file. Which of the two copies sits in the parameters
is recorded in the `swapped` buffer and saved too, so a checkpoint written in either mode loads into the
right place. The per-step decay ramps up as min(decay, (1 + t) / (10 + t)), so the first steps' random
weights do not linger in the average.
"""

import torch
from torch import Tensor, nn


def _buffer_name(parameter_name: str) -> str:
    return parameter_name.replace(".", "__")  # buffer names may not contain dots


class WeightAverage(nn.Module):
    def __init__(self, parameters: dict[str, nn.Parameter], decay: float):
        super().__init__()
        self.decay = decay
        self.names = list(parameters)
        for name, p in parameters.items():
            self.register_buffer(_buffer_name(name), p.detach().clone())
        self.register_buffer("steps", torch.zeros((), dtype=torch.long))
        self.register_buffer("swapped", torch.zeros((), dtype=torch.bool))

    def averages(self) -> list[Tensor]:
        return [getattr(self, _buffer_name(n)) for n in self.names]

    @torch.no_grad()
    def update(self, parameters: dict[str, nn.Parameter]) -> None:
        """One step of avg <- avg + (1 - decay_t) (w - avg); call after each optimizer step, in train mode."""
        if self.swapped:
            raise RuntimeError("the weight average was updated while swapped in (eval mode); call train() first.")
        decay = min(self.decay, (1.0 + self.steps.item()) / (10.0 + self.steps.item()))
        for name, avg in zip(self.names, self.averages(), strict=True):
            avg.lerp_(parameters[name].detach(), 1.0 - decay)
        self.steps += 1

    @torch.no_grad()
    def place(self, parameters: dict[str, nn.Parameter], averaged: bool) -> None:
        """Put the average (averaged=True) or the trained weights into `parameters`, swapping in place so
        the optimizer keeps its references to the same tensors."""
        if bool(self.swapped) == averaged:
            return
        for name, avg in zip(self.names, self.averages(), strict=True):
            trained = parameters[name].detach().clone()
            parameters[name].copy_(avg)
            avg.copy_(trained)
        self.swapped.fill_(averaged)

"""Small shared network pieces: MLPs, a frozen state normaliser."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int], activation: type[nn.Module] = nn.ReLU) -> nn.Sequential:
    layers: list[nn.Module] = []
    last = in_dim
    for width in hidden:
        layers += [nn.Linear(last, width), activation()]
        last = width
    layers.append(nn.Linear(last, out_dim))
    return nn.Sequential(*layers)


class Normalizer(nn.Module):
    """``(x - mean) / std`` with statistics fit once (on expert states, as the authors do) and then frozen."""

    def __init__(self, dim: int):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    def fit(self, x: np.ndarray | torch.Tensor, min_std: float = 1e-2) -> Normalizer:
        x = torch.as_tensor(np.asarray(x), dtype=torch.float32)
        self.mean.copy_(x.mean(0))
        self.std.copy_(x.std(0).clamp_min(min_std))
        return self

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def inverse(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.std + self.mean


def as_tensor(x: np.ndarray | torch.Tensor) -> torch.Tensor:
    return x if isinstance(x, torch.Tensor) else torch.as_tensor(np.asarray(x), dtype=torch.float32)


def numpy_mlp(seq: nn.Sequential, outputs: int | None = None):
    """A frozen float64 numpy copy of an `mlp` (Linear layers with ReLU or Tanh between them): ``f(x) -> y``.
    Per-step acting through numpy costs a third of torch's batch-1 overhead. `outputs` keeps only the first
    outputs of the last layer (the VAE encoder's latent mean, without its log-variance)."""
    layers = []
    last = max(i for i, m in enumerate(seq) if isinstance(m, nn.Linear))
    for i, m in enumerate(seq):
        if isinstance(m, nn.Linear):
            w, b = m.weight.detach().numpy().T.astype(np.float64), m.bias.detach().numpy().astype(np.float64)
            if i == last and outputs is not None:
                w, b = w[:, :outputs], b[:outputs]
            layers.append((w, b))
        elif isinstance(m, nn.Tanh):
            layers.append(np.tanh)
        elif isinstance(m, nn.ReLU):
            layers.append(lambda h: np.maximum(h, 0.0))
        else:
            raise TypeError(f"numpy_mlp cannot copy a {type(m).__name__} layer")

    def forward(x: np.ndarray) -> np.ndarray:
        for layer in layers:
            x = x @ layer[0] + layer[1] if isinstance(layer, tuple) else layer(x)
        return x

    return forward


def numpy_normalizer(norm: Normalizer):
    mean, std = norm.mean.numpy().astype(np.float64), norm.std.numpy().astype(np.float64)
    return (lambda x: (x - mean) / std), (lambda x: x * std + mean)


def minibatches(n: int, batch_size: int, generator: torch.Generator) -> list[torch.Tensor]:
    perm = torch.randperm(n, generator=generator)
    return [perm[i:i + batch_size] for i in range(0, n, batch_size)]

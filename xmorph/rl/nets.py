"""Small shared network pieces: MLPs, their optimiser, a frozen state normaliser, a beta-VAE's latent."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn


def gaussian_latent(encoded: torch.Tensor, sample: bool = True,
                    generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """A VAE encoder's output split into the mean and (clamped) log-variance of a diagonal Gaussian: the latent
    (drawn, or the mean) and the KL to N(0, I) per sample, averaged over latent dimensions as the authors do (the
    beta values of the paper's ablation are on this scale, not on the sum over dimensions)."""
    mu, log_var = encoded.chunk(2, dim=-1)
    log_var = log_var.clamp(-10.0, 5.0)
    if sample:
        noise = torch.randn_like(mu) if generator is None else torch.randn(mu.shape, generator=generator)
        z = mu + noise * (0.5 * log_var).exp()
    else:
        z = mu
    return z, 0.5 * (mu.pow(2) + log_var.exp() - 1.0 - log_var).mean(-1)


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int], activation: type[nn.Module] = nn.ReLU) -> nn.Sequential:
    layers: list[nn.Module] = []
    last = in_dim
    for width in hidden:
        layers += [nn.Linear(last, width), activation()]
        last = width
    layers.append(nn.Linear(last, out_dim))
    return nn.Sequential(*layers)


def adam(params, lr: float, **kwargs) -> torch.optim.Adam:
    """Adam with its fused kernel: on networks this small the default's per-tensor-group kernels cost several
    times as much per step."""
    return torch.optim.Adam(params, lr=lr, fused=True, **kwargs)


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


Affine = tuple[np.ndarray, np.ndarray]
"""(scale, shift): x -> x * scale + shift, elementwise."""


def numpy_mlp(seq: nn.Sequential | list[nn.Sequential], inputs: Affine | None = None, output: Affine | None = None,
              dtype: type = np.float32):
    """A frozen numpy copy of an `mlp` (Linear layers with ReLU or Tanh between them), ``f(x) -> y``, for acting
    one step at a time: numpy's per-call cost is a third of torch's at batch 1.

    `seq` may be a list of `mlp`s applied one after the other. The affine maps around the network, `inputs` before
    it (a normaliser: ``numpy_normalizer``) and `output` after it, are folded into the first and the last weight
    matrix, and so is each product of one mlp's last layer with the next one's first (no nonlinearity between
    them): at batch 1 the cost is the count of numpy calls, not their size. float32, torch's own precision: half
    the weights' bytes, which MuJoCo's step evicts from the cache between two calls."""
    seqs = list(seq) if isinstance(seq, list) else [seq]
    layers: list = []
    for part in seqs:
        for m in part:
            if isinstance(m, nn.Linear):
                w, b = m.weight.detach().double().numpy().T, m.bias.detach().double().numpy()
                if layers and isinstance(layers[-1], tuple):  # the previous mlp's last layer: one product
                    w0, b0 = layers.pop()
                    w, b = w0 @ w, b0 @ w + b
                layers.append((w, b))
            elif isinstance(m, nn.Tanh):
                layers.append(np.tanh)
            elif isinstance(m, nn.ReLU):
                layers.append(_relu)
            else:
                raise TypeError(f"numpy_mlp cannot copy a {type(m).__name__} layer")
    if inputs is not None:  # f((x * scale + shift) @ w + b) = f(x @ (scale * w) + (shift @ w + b))
        w, b = layers[0]
        layers[0] = (inputs[0][:, None] * w, inputs[1] @ w + b)
    if output is not None:  # (x @ w + b) * scale + shift
        w, b = layers[-1]
        layers[-1] = (w * output[0], b * output[0] + output[1])
    steps: list[list] = []  # [w, b, the nonlinearity after x @ w + b or None]
    for layer in layers:
        if isinstance(layer, tuple):
            steps.append([*(a.astype(dtype) for a in layer), None])
        else:
            steps[-1][2] = layer

    def forward(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype)  # a float64 input would promote every product back to float64
        for w, b, nonlinearity in steps:
            x = x @ w + b
            if nonlinearity is not None:
                x = nonlinearity(x)
        return x

    return forward


def _relu(h: np.ndarray) -> np.ndarray:
    return np.maximum(h, 0, out=h)  # in place: h is this call's own intermediate


def numpy_normalizer(norm: Normalizer) -> Affine:
    """`norm` as the (scale, shift) of x -> (x - mean) / std, in float64."""
    mean, std = norm.mean.double().numpy(), norm.std.double().numpy()
    return 1.0 / std, -mean / std


def minibatches(n: int, batch_size: int, generator: torch.Generator) -> list[torch.Tensor]:
    perm = torch.randperm(n, generator=generator)
    return [perm[i:i + batch_size] for i in range(0, n, batch_size)]

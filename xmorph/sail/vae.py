"""The state predictor f(s_t) -> s_{t+k}: a beta-VAE on expert states (Section 4.2), or a plain MLP (ablation).

The encoder maps s_t to a Gaussian latent, the decoder maps a latent sample to the predicted state; the loss is
MSE + beta * KL(q(z|s) || N(0, I)) (the paper's Eq. 1 with a Gaussian likelihood), both averaged over
dimensions as in the authors' code, which is the scale the paper's beta values refer to. Inference decodes the latent
mean. States are normalised with statistics of the expert states, frozen after fitting.

Two choices beyond the paper, both switchable:
- ``residual=True`` predicts s_{t+k} - s_t. The authors predict s_{t+k} directly, which on a 100 Hz body asks the
  network to reproduce the state to within one step's change; the residual form removes that burden.
- ``lookahead=k`` predicts k steps ahead, so subgoals can be set in time rather than raw control steps (bodies
  that run at different control rates need that).
- ``context_dim > 0`` conditions the prediction on the task's goal, f(s, goal). The maze goal moves from episode
  to episode (gymnasium-robotics adds up to a quarter cell of noise): an unconditioned predictor can only lead to
  the average goal, which a body with a 0.11-cell success radius (the ant) then misses.
- ``final_approach_cells=r`` (goal-conditioned, goal-space predictors only): within r of the goal the prediction
  is the goal itself. Off the expert's states the learnt f is an extrapolation, and in the goal's cell another
  body is off them: it enters where the point did not (docs/why-defaults.md).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from xmorph.goals import norm_last
from xmorph.rl.nets import Normalizer, adam, as_tensor, gaussian_latent, minibatches, mlp, numpy_mlp, numpy_normalizer


def lookahead_pairs(trajectories: Sequence[np.ndarray], k: int,
                    goals: Sequence[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(s_t, s_{t+k}) over each trajectory. Past its end the target is the last state (stay there) or, given
    each trajectory's goal in the same space, the goal: a demonstration ends as it enters the goal region, and
    staying targets would teach f to stop short of it, up to k steps' walk away from the goal."""
    xs, ys = [], []
    for i, states in enumerate(trajectories):
        t = np.arange(len(states))
        target = states[np.minimum(t + k, len(states) - 1)]
        if goals is not None:
            target[t + k > len(states) - 1] = goals[i]
        xs.append(states)
        ys.append(target)
    return np.concatenate(xs), np.concatenate(ys)


def _contexts(contexts: Sequence[np.ndarray] | None, trajectories: Sequence[np.ndarray]) -> np.ndarray:
    if contexts is None:
        return np.zeros((sum(len(s) for s in trajectories), 0))
    if len(contexts) != len(trajectories) or any(len(c) != len(s) for c, s in zip(contexts, trajectories)):
        raise ValueError("one context row per state is needed")
    return np.concatenate(contexts)


class StatePredictor(nn.Module):
    def __init__(self, state_dim: int, kind: str = "vae", beta: float = 0.05, hidden: int = 128,
                 latent_dim: int = 128, lookahead: int = 1, residual: bool = True, context_dim: int = 0,
                 final_approach_cells: float = 0.0):
        super().__init__()
        if kind not in ("vae", "mlp"):
            raise ValueError(f"state predictor kind must be 'vae' or 'mlp', got {kind!r}")
        if final_approach_cells and context_dim != state_dim:
            raise ValueError("final_approach_cells needs a goal-conditioned predictor on the goal space "
                             f"(context_dim == state_dim), got context_dim={context_dim}, state_dim={state_dim}")
        self.kwargs = {"state_dim": state_dim, "kind": kind, "beta": beta, "hidden": hidden, "latent_dim": latent_dim,
                       "lookahead": lookahead, "residual": residual, "context_dim": context_dim,
                       "final_approach_cells": final_approach_cells}
        self.final_approach_cells = final_approach_cells
        self.kind, self.beta, self.lookahead, self.residual = kind, beta, lookahead, residual
        self.context_dim, self.latent_dim = context_dim, latent_dim
        self.normalizer = Normalizer(state_dim)
        self.delta_norm = Normalizer(state_dim)  # residuals are small: give them unit scale, like the states
        self.context_norm = Normalizer(context_dim)
        inputs = state_dim + context_dim
        if kind == "vae":
            self.encoder = mlp(inputs, 2 * latent_dim, [hidden] * 3)
            self.decoder = mlp(latent_dim, state_dim, [hidden] * 2)
        else:
            self.net = mlp(inputs, state_dim, [hidden] * 3)

    def _out(self, x: torch.Tensor, context: torch.Tensor | None, sample: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised prediction and KL per sample (zero for the MLP)."""
        if self.context_dim:
            if context is None:
                raise ValueError("this state predictor is goal-conditioned: pass the context")
            x = torch.cat([x, self.context_norm(context)], dim=-1)
        if self.kind == "mlp":
            return self.net(x), torch.zeros(x.shape[0])
        z, kl = gaussian_latent(self.encoder(x), sample)
        return self.decoder(z), kl

    def _target(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self.delta_norm(y - x) if self.residual else y

    def loss(self, s: torch.Tensor, s_next: torch.Tensor,
             context: torch.Tensor | None = None) -> tuple[torch.Tensor, dict[str, float]]:
        x, y = self.normalizer(s), self.normalizer(s_next)
        pred, kl = self._out(x, context, sample=True)
        recon = F.mse_loss(pred, self._target(x, y))
        kl = kl.mean()
        total = recon + self.beta * kl if self.kind == "vae" else recon
        return total, {"recon": float(recon.detach()), "kl": float(kl.detach())}

    @torch.no_grad()
    def forward(self, s: torch.Tensor, context: torch.Tensor | None = None) -> torch.Tensor:
        """The predicted state k steps ahead, in the units of `s` (given the goal, if goal-conditioned)."""
        x = self.normalizer(s)
        pred, _ = self._out(x, context, sample=False)
        pred = self.normalizer.inverse(x + self.delta_norm.inverse(pred) if self.residual else pred)
        if self.final_approach_cells:
            near = (context - s).norm(dim=-1, keepdim=True) < self.final_approach_cells
            pred = torch.where(near, context.to(pred.dtype), pred)
        return pred

    def _latent_mean(self) -> nn.Sequential:
        """The encoder without its log-variance half, which inference does not need."""
        last = self.encoder[-1]
        head = nn.Linear(last.in_features, self.latent_dim)
        head.load_state_dict({"weight": last.weight[:self.latent_dim], "bias": last.bias[:self.latent_dim]})
        return nn.Sequential(*self.encoder[:-1], head)

    def numpy_forward(self):
        """A frozen numpy copy of `forward` for one state at a time: ``f(s, context) -> prediction``. The
        normalisers are folded into the network's first and last layers (`numpy_mlp`): with the residual,
        f(s) = s + std_s * delta_norm.inverse(net(x)), an affine map of the network's output."""
        scale_s, shift_s = numpy_normalizer(self.normalizer)
        scale_c, shift_c = numpy_normalizer(self.context_norm)
        inputs = (np.concatenate([scale_s, scale_c]), np.concatenate([shift_s, shift_c]))
        std_s, mean_s = self.normalizer.std.double().numpy(), self.normalizer.mean.double().numpy()
        if self.residual:
            std_d, mean_d = self.delta_norm.std.double().numpy(), self.delta_norm.mean.double().numpy()
            output = (std_s * std_d, std_s * mean_d)
        else:
            output = (std_s, mean_s)
        net = numpy_mlp(self.net if self.kind == "mlp" else [self._latent_mean(), self.decoder], inputs=inputs,
                        output=output)
        residual, conditioned, final_approach = self.residual, self.context_dim > 0, self.final_approach_cells

        def forward(s: np.ndarray, context: np.ndarray | None = None) -> np.ndarray:
            pred = net(np.concatenate([s, context], axis=-1) if conditioned else s)
            pred = s + pred if residual else pred
            if final_approach:
                near = norm_last(context - s) < final_approach
                pred = np.where(near, context, pred)
            return pred

        return forward

    def fit(self, trajectories: Sequence[np.ndarray], epochs: int = 200, batch_size: int = 256, lr: float = 3e-4,
            seed: int = 0, normalize: bool = True, contexts: Sequence[np.ndarray] | None = None) -> list[float]:
        """Train on expert state sequences (with the goal of each state, if goal-conditioned); returns the loss
        per epoch."""
        c = _contexts(contexts if self.context_dim else None, trajectories)
        goal_in_state_space = self.context_dim == self.kwargs["state_dim"]  # a goal-space f's context: the goal
        ends = [goal[-1] for goal in contexts] if goal_in_state_space else None
        s, s_next = lookahead_pairs(trajectories, self.lookahead, ends)
        s, s_next, c = as_tensor(s), as_tensor(s_next), as_tensor(c)
        if normalize:
            self.normalizer.fit(np.concatenate(list(trajectories)))
            if self.context_dim:
                self.context_norm.fit(c.numpy())
            with torch.no_grad():
                self.delta_norm.fit(self.normalizer(s_next) - self.normalizer(s), min_std=1e-4)
        gen = torch.Generator().manual_seed(seed)
        torch.manual_seed(seed)
        opt = adam(self.parameters(), lr=lr)
        history = []
        for _ in range(epochs):
            total = 0.0
            for idx in minibatches(len(s), batch_size, gen):
                loss, _ = self.loss(s[idx], s_next[idx], c[idx] if self.context_dim else None)
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(idx)
            history.append(total / len(s))
        return history

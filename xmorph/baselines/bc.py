"""Behavioural cloning: regress the expert's actions on what the policy observes (needs expert actions, so the
expert and the imitator must share an action space: the same body, or a mismatched copy of it).

The policy is SAIL's (`ActorCritic`'s Gaussian MLP, inputs normalised by the demonstrations' statistics), so
a BC policy can also initialise GAIL ("BC-initialised GAIL" of the paper's tables), start SAIL's exploration
(`explore='bc'`) or be compared with SAIL's pre-trained policy directly.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from xmorph.config import ConfigError
from xmorph.demos import Trajectory
from xmorph.errors import XmorphError
from xmorph.rl.algorithm import Algorithm
from xmorph.rl.nets import adam, as_tensor, gaussian_latent, mlp
from xmorph.rl.policy import policy_entry
from xmorph.rl.ppo import ActorCritic
from xmorph.runs import Run, default_run_name
from xmorph.tasks import ImitationSetup, make_task


@dataclass
class BCConfig(ImitationSetup):
    """A behavioural-cloning run; `behavioural_cloning` reads only `updates`, `batch_size`, `lr` and `seed`."""

    seed: int = 0
    """Seeds the policy's initial weights and the minibatches."""
    hidden: tuple[int, ...] = (256, 256, 256)
    """The policy's hidden widths."""
    updates: int = 5000
    """Minibatch updates."""
    batch_size: int = 256
    """Minibatch size."""
    lr: float = 1e-3
    """Adam's step size."""
    vae_beta: float | None = None
    """None: plain BC (an MLP). A number: VAE-BC (the paper's Table 4), the policy's mean a beta-VAE from the
    observation to the action (encoder `hidden`, decoder its first two widths, latent 128), trained with this
    weight on the KL term and acting by the encoder's mean."""
    eval_episodes: int = 20
    """Episodes of the final evaluation."""

    bounds = {"seed": ">= 0", "hidden": ">= 1", "updates": ">= 1", "batch_size": ">= 1", "lr": "> 0",
              "vae_beta": ">= 0", "eval_episodes": ">= 1"}

    def __post_init__(self):
        super().__post_init__()
        if self.vae_beta is not None and len(self.hidden) < 2:
            raise ConfigError(f"vae_beta needs at least two hidden widths, got {self.hidden}")

    @property
    def policy_hidden(self) -> tuple[int, ...]:
        """The deployed policy's hidden widths: VAE-BC's encoder and decoder folded into one MLP."""
        return self.hidden if self.vae_beta is None else (*self.hidden, *self.hidden[:2])


def behavioural_cloning(demos: Sequence[Trajectory], ac: ActorCritic, cfg: BCConfig = BCConfig()) -> list[float]:
    """Fit `ac.policy`'s mean to the demonstrations' actions (MSE; with `cfg.vae_beta`, a beta-VAE's loss);
    returns the loss every 100 updates."""
    obs = np.concatenate([d.policy_inputs()[:-1] for d in demos])  # the last observation has no action
    actions = np.concatenate([d.actions for d in demos])
    if actions.shape[1] != ac.policy.kwargs["act_dim"]:
        raise XmorphError(f"behavioural cloning needs the expert's actions in the imitator's action space: the "
                          f"demonstrations act with {actions.shape[1]} dims, the imitator with "
                          f"{ac.policy.kwargs['act_dim']}")
    ac.policy.normalizer.fit(obs)
    obs_t, actions_t = as_tensor(obs), as_tensor(actions).clamp(-1.0, 1.0)
    gen = torch.Generator().manual_seed(cfg.seed)
    vae = None if cfg.vae_beta is None else ActionVAE(obs.shape[1], actions.shape[1], cfg.hidden)
    fitted = ac.policy.mean if vae is None else vae
    opt = adam(fitted.parameters(), lr=cfg.lr)
    history = []
    for k in range(cfg.updates):
        idx = torch.randint(len(obs_t), (cfg.batch_size,), generator=gen)
        if vae is None:
            loss = (ac.policy(obs_t[idx])[0] - actions_t[idx]).pow(2).mean()
        else:
            loss = vae.loss(ac.policy.normalizer(obs_t[idx]), actions_t[idx], cfg.vae_beta, gen)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if k % 100 == 0:
            history.append(float(loss.detach()))
    if vae is not None:
        vae.fold_into(ac.policy.mean)
    return history


class ActionVAE(nn.Module):
    """VAE-BC's network: a beta-VAE from the (normalised) observation to the action, shaped as SAIL's state
    predictor (encoder -> mean and log-variance of a 128-d latent -> decoder)."""

    latent_dim: ClassVar[int] = 128

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int]):
        super().__init__()
        self.encoder = mlp(obs_dim, 2 * self.latent_dim, hidden)
        self.decoder = mlp(self.latent_dim, act_dim, hidden[:2])

    def loss(self, x: torch.Tensor, actions: torch.Tensor, beta: float, gen: torch.Generator) -> torch.Tensor:
        z, kl = gaussian_latent(self.encoder(x), generator=gen)
        return (self.decoder(z) - actions).pow(2).mean() + beta * kl.mean()

    @torch.no_grad()
    def fold_into(self, mean: nn.Sequential) -> None:
        """Write the inference path (the encoder's mean through the decoder) into `mean`, an MLP of hidden widths
        (*encoder's, *decoder's): the latent mean's layer and the decoder's first are one linear map."""
        enc = [m for m in self.encoder if isinstance(m, nn.Linear)]
        dec = [m for m in self.decoder if isinstance(m, nn.Linear)]
        out = [m for m in mean if isinstance(m, nn.Linear)]
        head_w, head_b = enc[-1].weight[:self.latent_dim], enc[-1].bias[:self.latent_dim]
        folded = [(m.weight, m.bias) for m in enc[:-1]]
        folded.append((dec[0].weight @ head_w, dec[0].weight @ head_b + dec[0].bias))
        folded += [(m.weight, m.bias) for m in dec[1:]]
        if [w.shape for w, _ in folded] != [m.weight.shape for m in out]:
            raise XmorphError("VAE-BC: the policy's widths do not match its encoder's and decoder's")
        for layer, (w, b) in zip(out, folded):
            layer.weight.copy_(w)
            layer.bias.copy_(b)


class BC(Algorithm):
    """Behavioural cloning as a method with its own run folder: ``BC(expert=..., imitator=...).learn()``."""

    config_class: ClassVar[type[BCConfig]] = BCConfig
    name: ClassVar[str] = "bc"
    config: BCConfig

    def learn(self, updates: int | None = None, *, run_dir: str | os.PathLike | None = None, resume: bool = False,
              progress: bool = True):
        """Fit the policy (`updates` minibatch updates, default the config's) into `run_dir`, evaluate it, and
        checkpoint it there. A run folder that holds a finished fit is read back (`resume`); BC has no
        partial state worth resuming, so an unfinished one is fitted again."""
        if updates is not None:
            self.config = self.config.replace(updates=updates)
        if resume and run_dir is not None and (Path(run_dir) / "config.yaml").is_file():
            self.run = self._open_run(run_dir)
            self.run.lock()
            if self.run.load_checkpoint() is not None:
                self._policy = type(self).load(run_dir)._policy
                self.run.close()
                return self
            self.run.truncate_metrics(-1)  # an unfinished fit is fitted again
        else:
            cfg = self.config
            default = Path("runs") / default_run_name(self.name, cfg.expert, cfg.imitator, cfg.maze or "task")
            self.run = Run(run_dir or default, self.config_record())
            self.run.lock()
        cfg = self.config
        task = make_task(cfg.imitator, cfg.maze)
        try:
            demos = cfg.demonstrations(cfg.seed)
            torch.manual_seed(cfg.seed)  # the policy's initial weights too: a BC run gives one result
            ac = ActorCritic(task.obs_dim, task.act_dim, hidden=cfg.policy_hidden, cell_size=task.cell_size,
                             goal_input=task.goal_input)
            for k, loss in enumerate(behavioural_cloning(demos, ac, cfg)):
                self.run.log(k * 100, bc_loss=loss)
            evaluation = task.evaluate(ac.policy.frozen_act(), cfg.eval_episodes)
            self.run.log(cfg.updates, **{f"eval/{k}": v for k, v in evaluation.items() if v is not None})
            self.run.save_training_state(cfg.updates, {"actor_critic": ac}, policy=policy_entry(ac.policy))
        finally:
            task.close()
            self.run.close()
        self._policy = ac.policy
        self._actor = None
        return self

    def evaluate(self, episodes: int | None = None) -> dict[str, Any]:
        """The deployed policy's score on the imitator's task."""
        task = make_task(self.config.imitator, self.config.maze)
        try:
            return task.evaluate(self.actor(), episodes or self.config.eval_episodes)
        finally:
            task.close()

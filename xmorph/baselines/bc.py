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

from xmorph.config import ConfigError
from xmorph.demos import Trajectory
from xmorph.errors import XmorphError
from xmorph.rl.algorithm import Algorithm
from xmorph.rl.nets import as_tensor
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
    eval_episodes: int = 20
    """Episodes of the final evaluation."""

    def __post_init__(self):
        super().__post_init__()
        if self.updates < 1:
            raise ConfigError(f"updates must be at least 1, got {self.updates}")


def behavioural_cloning(demos: Sequence[Trajectory], ac: ActorCritic, cfg: BCConfig = BCConfig()) -> list[float]:
    """Fit `ac.policy`'s mean to the demonstrations' actions (MSE); returns the loss every 100 updates."""
    obs = np.concatenate([d.policy_inputs()[:-1] for d in demos])  # the last observation has no action
    actions = np.concatenate([d.actions for d in demos])
    if actions.shape[1] != ac.policy.kwargs["act_dim"]:
        raise XmorphError(f"behavioural cloning needs the expert's actions in the imitator's action space: the "
                          f"demonstrations act with {actions.shape[1]} dims, the imitator with "
                          f"{ac.policy.kwargs['act_dim']}")
    ac.policy.normalizer.fit(obs)
    obs_t, actions_t = as_tensor(obs), as_tensor(actions).clamp(-1.0, 1.0)
    gen = torch.Generator().manual_seed(cfg.seed)
    opt = torch.optim.Adam(ac.policy.mean.parameters(), lr=cfg.lr)
    history = []
    for k in range(cfg.updates):
        idx = torch.randint(len(obs_t), (cfg.batch_size,), generator=gen)
        loss = (ac.policy(obs_t[idx])[0] - actions_t[idx]).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if k % 100 == 0:
            history.append(float(loss.detach()))
    return history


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
            ac = ActorCritic(task.obs_dim, task.act_dim, hidden=cfg.hidden, cell_size=task.cell_size,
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

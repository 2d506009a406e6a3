"""Adversarial imitation on xmorph's PPO, tasks, demonstrations and evaluation, so that differences from SAIL come
from the methods (the baselines of the paper's Tables 1, 4 and 5). `GAIL` and `AIRL` are small subclasses that
bring their discriminator.

    for each iteration:                                    (the shared loop, `xmorph.rl.algorithm`)
        collect `steps_per_iteration` steps of the stochastic policy
        train the discriminator: expert transitions against the policy's
        reward = the discriminator's reward form; PPO update (no prior)

`bc_init` starts the policy from behavioural cloning (the paper's "BC-initialised GAIL").
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from xmorph.baselines.bc import BCConfig, behavioural_cloning
from xmorph.errors import XmorphError
from xmorph.rl.algorithm import OnPolicyAlgorithm, OnPolicyConfig
from xmorph.rl.nets import Normalizer, adam, as_tensor
from xmorph.rl.ppo import ActorCritic, PolicyAverage, PPOConfig
from xmorph.rl.rollout import Rollout, absorb_failures, collect
from xmorph.runs import Stateful
from xmorph.tasks import ImitationSetup, make_task


@dataclass
class AdversarialConfig(OnPolicyConfig, ImitationSetup):
    """A GAIL or AIRL run."""

    bc_init: bool = False
    """Start the policy from behavioural cloning (the paper's BC-initialised GAIL)."""
    bc_updates: int = 5000
    """Minibatch updates of that behavioural cloning."""
    disc_steps: int = 30
    """Discriminator updates per iteration."""
    disc_batch: int = 256
    """Discriminator minibatch size (expert and imitator each)."""
    disc_lr: float = 3e-4
    """The discriminator's Adam step size."""
    disc_hidden: tuple[int, ...] = (128, 128)
    """The discriminator's hidden widths."""
    grad_penalty: float = 1.0
    """Gradient penalty on the discriminator at the expert's data (keeps the reward smooth); 0 switches it off."""
    absorbing_failures: bool | None = None
    """A failure that ends the episode counts as staying in the failed state for ever; None: the method's own
    choice (AIRL yes, GAIL no: see docs/why-defaults.md)."""
    end_on_flip: bool = False
    """End a training episode at a flip, as `SAILConfig.end_on_flip`."""
    init_log_std: float = float(np.log(0.3))
    """The policy's initial log-std."""
    value_warmup: int = 5
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(kl_coef=0.0))

    bounds = {"bc_updates": ">= 0", "disc_steps": ">= 0", "disc_batch": ">= 1", "disc_lr": "> 0",
              "disc_hidden": ">= 1", "grad_penalty": ">= 0"}


class AdversarialImitation(OnPolicyAlgorithm):
    """What GAIL and AIRL share: expert transitions, a discriminator trained against the policy's, its reward."""

    config_class: ClassVar[type[AdversarialConfig]] = AdversarialConfig
    absorbs_failures: ClassVar[bool] = False
    """`absorbing_failures` when the config leaves it None."""
    config: AdversarialConfig

    def _discriminator(self) -> nn.Module:
        raise NotImplementedError

    def run_name_parts(self) -> list[str]:
        cfg = self.config
        return [self.name, cfg.expert, cfg.imitator, cfg.maze or "task"]

    def _setup(self) -> None:
        cfg = self.config
        self.task = make_task(cfg.imitator, cfg.maze, end_on_flip=cfg.end_on_flip, eval_envs=cfg.num_envs)
        self.env, self.inputs = self.task.env, self.task.inputs
        self.demos = cfg.demonstrations(cfg.seed)
        self.expert = _expert_transitions(self.demos, self.task)
        # what the policy saw at those states (the ant's states leave out the contact forces it observes)
        self.expert_inputs = as_tensor(np.concatenate([d.policy_inputs()[:-1] for d in self.demos]))
        self.ac = ActorCritic(self.task.obs_dim, self.task.act_dim, hidden=cfg.hidden, cell_size=self.task.cell_size,
                              init_log_std=cfg.init_log_std, goal_input=self.task.goal_input,
                              value_hidden=cfg.value_hidden)
        self.disc = self._discriminator()
        self.disc.state_norm.fit(self.expert["s"])
        self.optimizer = adam(self.ac.parameters(), lr=cfg.ppo.lr)
        self.deployed = PolicyAverage(self.ac.policy, cfg.ppo.average_decay)
        self.disc_optimizer = adam(self.disc.parameters(), lr=cfg.disc_lr)

    def _pretrain_stages(self) -> list[tuple[str, Callable[[], None]]]:
        return [("bc" if self.config.bc_init else "inputs", self._fit_inputs_and_clone)]

    def _fit_inputs_and_clone(self) -> None:
        self.ac.policy.normalizer.fit(np.concatenate([d.policy_inputs() for d in self.demos]))
        if self.config.bc_init:
            behavioural_cloning(self.demos, self.ac, BCConfig(updates=self.config.bc_updates, seed=self.config.seed))

    def _init_metrics(self) -> dict[str, Any]:
        return {f"init/{k}": v for k, v in self.evaluate().items()}

    def _collect(self, rng: np.random.Generator) -> Rollout:
        rollout = collect(self.collect_envs, self.ac.policy, self.config.steps_per_iteration, rng,
                          self.task.inputs)
        rollout.states = self.task.states_from_inputs(rollout.obs)
        rollout.next_states = self.task.states_from_inputs(rollout.next_obs)
        return rollout

    def _rewards(self, rollout: Rollout, gen: torch.Generator) -> tuple[np.ndarray, dict[str, float]]:
        """Train the discriminator, then relabel: its reward for each transition, a failed step's absorbed."""
        imitator = {"s": as_tensor(rollout.states), "a": as_tensor(rollout.actions),
                    "s_next": as_tensor(rollout.next_states), "done": as_tensor(rollout.terminated),
                    "log_pi": as_tensor(rollout.log_probs)}
        with self._timed("discriminator"):
            loss = self.update_discriminator(imitator, gen)
        rewards = self.disc.reward(**imitator).numpy().astype(np.float32)
        absorbing = self.absorbs_failures if self.config.absorbing_failures is None else self.config.absorbing_failures
        if absorbing:
            rewards = absorb_failures(rewards, rollout.failed, self.config.ppo.gamma)
        return rewards, {"disc_loss": loss}

    def update_discriminator(self, imitator: Mapping[str, torch.Tensor], gen: torch.Generator) -> float:
        """Logistic loss, expert = 1, imitator = 0, plus a gradient penalty at the expert's states."""
        cfg = self.config
        total = 0.0
        n_e, n_i = len(self.expert["s"]), len(imitator["s"])
        for _ in range(cfg.disc_steps):
            ie = torch.randint(n_e, (cfg.disc_batch,), generator=gen)
            ii = torch.randint(n_i, (cfg.disc_batch,), generator=gen)
            exp = {k: v[ie] for k, v in self.expert.items()}
            imi = {k: v[ii] for k, v in imitator.items()}
            exp["s"] = exp["s"].clone().requires_grad_(cfg.grad_penalty > 0)
            with torch.no_grad():  # AIRL's logit needs log pi(a|s) of the expert's actions under the current policy
                exp["log_pi"] = self._expert_log_pi(ie, exp["a"])
            le, li = self.disc.logits(**exp), self.disc.logits(**imi)
            loss = F.binary_cross_entropy_with_logits(le, torch.ones_like(le)) + \
                F.binary_cross_entropy_with_logits(li, torch.zeros_like(li))
            if cfg.grad_penalty > 0:
                grad, = torch.autograd.grad(le.sum(), exp["s"], create_graph=True)
                loss = loss + cfg.grad_penalty * grad.pow(2).sum(-1).mean()
            self.disc_optimizer.zero_grad()
            loss.backward()
            self.disc_optimizer.step()
            total += float(loss.detach())
        return total / max(cfg.disc_steps, 1)

    def _expert_log_pi(self, index: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return torch.zeros(len(index))

    def _parts(self) -> dict[str, Stateful]:
        return {"discriminator": self.disc, "disc_optimizer": self.disc_optimizer}


class Discriminator(nn.Module):
    """Logits of "expert" for transitions (s, a, s', done, log pi), on states normalised by the expert's."""

    def __init__(self, state_dim: int):
        super().__init__()
        self.state_norm = Normalizer(state_dim)

    def logits(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        raise NotImplementedError

    @torch.no_grad()
    def reward(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        raise NotImplementedError


def _expert_transitions(demos, task) -> dict[str, torch.Tensor]:
    s = np.concatenate([d.states[:-1] for d in demos])
    s_next = np.concatenate([d.states[1:] for d in demos])
    a = np.concatenate([d.actions for d in demos])
    done = np.concatenate([np.r_[np.zeros(len(d) - 1), float(d.terminated)] for d in demos])
    if s.shape[1] != task.state_dim:
        raise XmorphError(f"the expert's states have {s.shape[1]} dims, the imitator's {task.state_dim}: "
                          "GAIL and AIRL compare whole states, so the bodies must observe alike")
    return {"s": as_tensor(s), "a": as_tensor(a), "s_next": as_tensor(s_next), "done": as_tensor(done)}


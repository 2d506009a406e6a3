"""GAIL and AIRL on xmorph's PPO, tasks, demonstrations and evaluation, so that differences from SAIL come from
the methods (the baselines of the paper's Tables 4-5).

    for each iteration:
        collect `steps_per_iteration` steps of the stochastic policy
        train the discriminator: expert transitions against the policy's
        reward = the discriminator's reward form; PPO update (no prior)

- GAIL (Ho & Ermon, 2016): D(s, a) = sigmoid(logit(s, a)) on state-action pairs; reward -log(1 - D), which is
  softplus(logit). Needs the expert's actions in the imitator's action space.
- AIRL, state-only (Fu et al., 2018): logit = f(s, s') - log pi(a|s) with f = g(s) + gamma h(s') - h(s); reward
  f(s, s') - log pi(a|s) = the logit. The reward shaping g sees states only, so it transfers across dynamics.
- `bc_init`: the policy starts from behavioural cloning (the paper's "BC-initialised GAIL").

States are the task's body states (`xmorph.tasks`); runs write config, metrics and checkpoints and resume.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from tqdm.auto import tqdm

from xmorph.baselines.bc import BCConfig, behavioural_cloning
from xmorph.errors import XmorphError
from xmorph.rl.policy import policy_entry
from xmorph.runs import Run, Stateful
from xmorph.rl.nets import Normalizer, as_tensor, mlp
from xmorph.rl.ppo import (ActorCritic, PolicyAverage, PPOConfig, RunConfig, gaussian_log_prob, ppo_update,
                             progress_remaining)
from xmorph.rl.rollout import Rollout, absorb_failures, collect, ppo_batch
from xmorph.tasks import expert_demonstrations, make_task

METHODS = ("gail", "airl")


@dataclass
class AdversarialConfig(RunConfig):
    method: str = "gail"
    expert: str = "point"
    imitator: str = "point"
    maze: str | None = "umaze"
    demos: str | None = None
    num_demos: int = 50
    demo_noise: float = 0.1
    seed: int = 0
    bc_init: bool = False
    bc_updates: int = 5000
    iterations: int = 100
    steps_per_iteration: int = 2048
    disc_steps: int = 30
    disc_batch: int = 256
    disc_lr: float = 3e-4
    disc_hidden: tuple[int, ...] = (128, 128)
    grad_penalty: float = 1.0
    """Gradient penalty on the discriminator at the expert's data (keeps the reward smooth, as in DAC/GAIL
    implementations); 0 switches it off."""
    absorbing_failures: bool | None = None
    """A failure that ends the episode (an ant falling) counts as staying in the failed state for ever: the
    failed step's reward r becomes r / (1 - gamma), as in SAIL (`SAILConfig.absorbing_failures`). None: on for
    AIRL, off for GAIL. AIRL's reward, the logit, turns negative once the discriminator learns, and then falling
    early pays: without this its heavy and light ants' episodes lasted 8-67 steps on average in the suite's
    cells (benchmarks/results/mismatch_ant.json of 861201b, mismatch_heavy_ant_contact_forces.json). GAIL's
    reward -log(1 - D) is positive, so r for ever would pay the fall instead (its light ant fell within 52 steps
    with it, benchmarks/results/mismatch_ant_gail_absorbing.json); ending the episode already gives it the 0
    that an absorbing state the expert never visits would earn."""
    end_on_flip: bool = False
    """End a training episode at a flip, as `SAILConfig.end_on_flip`."""
    hidden: tuple[int, ...] = (256, 256, 256)
    init_log_std: float = float(np.log(0.3))
    value_warmup: int = 5
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(kl_coef=0.0))
    eval_every: int = 10
    eval_episodes: int = 20
    checkpoint_every: int = 10
    torch_threads: int | None = None


class Discriminator(nn.Module):
    """Logits of "expert" for transitions (s, a, s'), in the GAIL or the state-only AIRL form."""

    def __init__(self, method: str, state_dim: int, act_dim: int, hidden: tuple[int, ...], gamma: float):
        super().__init__()
        if method not in METHODS:
            raise XmorphError(f"adversarial method must be one of {METHODS}, got {method!r}")
        self.method, self.gamma = method, gamma
        self.state_norm = Normalizer(state_dim)
        if method == "gail":
            self.net = mlp(state_dim + act_dim, 1, hidden, nn.Tanh)
        else:
            self.g = mlp(state_dim, 1, hidden, nn.Tanh)
            self.h = mlp(state_dim, 1, hidden, nn.Tanh)

    def f(self, s: torch.Tensor, s_next: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
        """AIRL's f(s, s') = g(s) + gamma (1 - done) h(s') - h(s)."""
        x, y = self.state_norm(s), self.state_norm(s_next)
        return (self.g(x) + self.gamma * (1.0 - done)[:, None] * self.h(y) - self.h(x)).squeeze(-1)

    def logits(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        if self.method == "gail":
            return self.net(torch.cat([self.state_norm(s), a.clamp(-1.0, 1.0)], dim=-1)).squeeze(-1)
        return self.f(s, s_next, done) - log_pi

    @torch.no_grad()
    def reward(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        logit = self.logits(s, a, s_next, done, log_pi)
        return F.softplus(logit) if self.method == "gail" else logit  # -log(1-D), resp. log D - log(1-D)


def _expert_transitions(demos, task) -> dict[str, torch.Tensor]:
    s = np.concatenate([d.states[:-1] for d in demos])
    s_next = np.concatenate([d.states[1:] for d in demos])
    a = np.concatenate([d.actions for d in demos])
    done = np.concatenate([np.r_[np.zeros(len(d) - 1), float(d.terminated)] for d in demos])
    if s.shape[1] != task.state_dim:
        raise XmorphError(f"the expert's states have {s.shape[1]} dims, the imitator's {task.state_dim}: "
                          "GAIL and AIRL compare whole states, so the bodies must observe alike")
    return {"s": as_tensor(s), "a": as_tensor(a), "s_next": as_tensor(s_next), "done": as_tensor(done)}


class AdversarialTrainer:
    def __init__(self, config: AdversarialConfig, run: Run):
        self.cfg = cfg = config
        self.run = run
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        if cfg.method == "airl" and cfg.maze:
            raise XmorphError("AIRL needs log pi(a|s) at the expert's states, which in a maze lack the goal the "
                              "policy sees: run it on a Gymnasium task (maze None)")
        self.task = make_task(cfg.imitator, cfg.maze, end_on_flip=cfg.end_on_flip)
        self.demos = expert_demonstrations(cfg.expert, cfg.imitator, cfg.maze, cfg.demos, cfg.num_demos,
                                           cfg.demo_noise, cfg.seed)
        self.expert = _expert_transitions(self.demos, self.task)
        # what the policy saw at those states (the ant's states leave out the contact forces it observes)
        self.expert_inputs = as_tensor(np.concatenate([d.policy_inputs()[:-1] for d in self.demos]))
        if cfg.method == "gail" and self.expert["a"].shape[1] != self.task.act_dim:
            raise XmorphError("GAIL discriminates state-action pairs: the expert must act in the imitator's "
                              "action space (use AIRL or SAIL across bodies)")
        self.ac = ActorCritic(self.task.obs_dim, self.task.act_dim, hidden=cfg.hidden, cell_size=self.task.cell_size,
                              init_log_std=cfg.init_log_std, goal_input=self.task.goal_input)
        self.disc = Discriminator(cfg.method, self.task.state_dim, self.task.act_dim, cfg.disc_hidden,
                                  cfg.ppo.gamma)
        self.disc.state_norm.fit(self.expert["s"])
        self.optimizer = torch.optim.Adam(self.ac.parameters(), lr=cfg.ppo.lr)
        self.deployed = PolicyAverage(self.ac.policy, cfg.ppo.average_decay)
        self.disc_optimizer = torch.optim.Adam(self.disc.parameters(), lr=cfg.disc_lr)
        self.iteration = self.env_steps = 0

    def train(self, resume: bool = False, progress: bool = True) -> dict[str, Any]:
        cfg = self.cfg
        if not (resume and self.load()):
            self.ac.policy.normalizer.fit(np.concatenate([d.policy_inputs() for d in self.demos]))
            if cfg.bc_init:
                behavioural_cloning(self.demos, self.ac, BCConfig(updates=cfg.bc_updates, seed=cfg.seed))
            self.deployed.restart(self.ac.policy)
            self.run.log(0, env_steps=0, **{f"init/{k}": v for k, v in self.evaluate().items()})
            self.save()
        bar = tqdm(total=cfg.iterations, initial=self.iteration, desc=cfg.method.upper(), unit="it",
                   disable=not progress)
        while self.iteration < cfg.iterations:
            self.iteration += 1
            start = time.perf_counter()
            rng, gen = self._iteration_rngs()
            rollout, imitator = self.collect(rng)
            disc_loss = self.update_discriminator(imitator, gen)
            rewards = self.relabel_rewards(imitator, rollout.failed)
            batch = ppo_batch(self.ac, rollout, rewards, cfg.ppo)
            stats = ppo_update(self.ac, self.optimizer, batch, cfg.ppo, gen,
                               update_policy=self.iteration > cfg.value_warmup,
                               progress=progress_remaining(self.iteration, cfg.iterations))
            self.deployed.update(self.ac.policy)
            self.env_steps += cfg.steps_per_iteration
            metrics = {"env_steps": self.env_steps, "disc_loss": disc_loss, "reward_mean": float(rewards.mean()),
                       "env_reward_per_step": float(rollout.rewards.mean()),
                       "iteration_seconds": time.perf_counter() - start, **stats}
            if self.iteration % cfg.eval_every == 0 or self.iteration == cfg.iterations:
                metrics.update({f"eval/{k}": v for k, v in self.evaluate().items()})
            if self.iteration == cfg.iterations and self.deployed.averaging:  # what the average is worth
                metrics.update({f"eval_last_policy/{k}": v for k, v in self.evaluate(self.ac.policy).items()})
            self.run.log(self.iteration, **metrics)
            if self.iteration % cfg.checkpoint_every == 0 or self.iteration == cfg.iterations:
                self.save()
            bar.update(1)
        bar.close()
        return self.run.metrics()[-1]

    def _iteration_rngs(self) -> tuple[np.random.Generator, torch.Generator]:
        """This iteration's randomness, from (seed, iteration) alone, so that a resumed run draws the same."""
        seed, it = self.cfg.seed, self.iteration
        return np.random.default_rng([seed, 2, it]), torch.Generator().manual_seed(
            int(np.random.SeedSequence([seed, 3, it]).generate_state(1)[0]))

    def collect(self, rng: np.random.Generator) -> tuple[Rollout, dict[str, torch.Tensor]]:
        """`steps_per_iteration` steps of the stochastic policy, and its transitions as the discriminator sees
        them (states, actions, next states, terminations, log pi)."""
        rollout = collect(self.task.env, self.ac.policy, self.cfg.steps_per_iteration, rng, self.task.inputs)
        imitator = {"s": as_tensor(self.task.states_from_inputs(rollout.obs)), "a": as_tensor(rollout.actions),
                    "s_next": as_tensor(self.task.states_from_inputs(rollout.next_obs)),
                    "done": as_tensor(rollout.terminated), "log_pi": as_tensor(rollout.log_probs)}
        return rollout, imitator

    @property
    def absorbs_failures(self) -> bool:
        absorbing = self.cfg.absorbing_failures
        return self.cfg.method == "airl" if absorbing is None else absorbing

    def relabel_rewards(self, imitator: dict[str, torch.Tensor], failed: np.ndarray) -> np.ndarray:
        """The discriminator's reward for each transition, a failed step's absorbed (`absorbing_failures`)."""
        rewards = self.disc.reward(**imitator).numpy().astype(np.float32)
        if self.absorbs_failures:
            rewards = absorb_failures(rewards, failed, self.cfg.ppo.gamma)
        return rewards

    def update_discriminator(self, imitator: dict[str, torch.Tensor], gen: torch.Generator) -> float:
        """Logistic loss, expert = 1, imitator = 0, plus a gradient penalty at the expert's states."""
        total = 0.0
        n_e, n_i = len(self.expert["s"]), len(imitator["s"])
        for _ in range(self.cfg.disc_steps):
            ie = torch.randint(n_e, (self.cfg.disc_batch,), generator=gen)
            ii = torch.randint(n_i, (self.cfg.disc_batch,), generator=gen)
            exp = {k: v[ie] for k, v in self.expert.items()}
            imi = {k: v[ii] for k, v in imitator.items()}
            exp["s"] = exp["s"].clone().requires_grad_(self.cfg.grad_penalty > 0)
            with torch.no_grad():  # AIRL needs log pi(a|s) of the expert's actions under the current policy
                exp["log_pi"] = self._log_pi(self.expert_inputs[ie], exp["a"]) if self.cfg.method == "airl" \
                    else torch.zeros(len(ie))
            le, li = self.disc.logits(**exp), self.disc.logits(**imi)
            loss = F.binary_cross_entropy_with_logits(le, torch.ones_like(le)) + \
                F.binary_cross_entropy_with_logits(li, torch.zeros_like(li))
            if self.cfg.grad_penalty > 0:
                grad, = torch.autograd.grad(le.sum(), exp["s"], create_graph=True)
                loss = loss + self.cfg.grad_penalty * grad.pow(2).sum(-1).mean()
            self.disc_optimizer.zero_grad()
            loss.backward()
            self.disc_optimizer.step()
            total += float(loss.detach())
        return total / max(self.cfg.disc_steps, 1)

    def _log_pi(self, inputs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """log pi(a|s), from the policy's inputs at s."""
        mean, log_std = self.ac.policy(inputs)
        return gaussian_log_prob(actions, mean, log_std)

    def evaluate(self, policy: torch.nn.Module | None = None) -> dict[str, Any]:
        """`eval_episodes` episodes of `policy`'s mean action; by default of the deployed policy (`PolicyAverage`)."""
        policy = self.deployed.policy if policy is None else policy
        return self.task.evaluate(policy.frozen_act(), self.cfg.eval_episodes)

    def _parts(self) -> dict[str, Stateful]:
        return {"actor_critic": self.ac, "optimizer": self.optimizer, "discriminator": self.disc,
                "disc_optimizer": self.disc_optimizer,
                **({"policy_average": self.deployed} if self.deployed.averaging else {})}

    def save(self) -> Path:
        return self.run.save_training_state(self.iteration, self._parts(), policy=policy_entry(self.deployed.policy),
                                            iteration=self.iteration, env_steps=self.env_steps)

    def load(self) -> bool:
        state = self.run.load_training_state(self._parts())
        if state is None:
            return False
        self.iteration, self.env_steps = state["iteration"], state["env_steps"]
        return True


def train_adversarial(config: AdversarialConfig | None, run_dir: str | Path, resume: bool = False,
                      progress: bool = True) -> dict[str, Any]:
    """GAIL or AIRL into `run_dir` (resuming it, with the config saved there, if asked); returns the last logged
    metrics."""
    if resume:
        run = Run(run_dir, resume=True)
        config = AdversarialConfig.from_dict(run.config)
    else:
        run = Run(run_dir, config.to_dict())
    trainer = AdversarialTrainer(config, run)
    try:
        return trainer.train(resume=resume, progress=progress)
    finally:
        run.close()
        trainer.task.close()

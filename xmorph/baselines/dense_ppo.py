"""Plain PPO on a maze's dense reward (gymnasium-robotics' exp(-distance to goal)): no demonstrations, no prior.

The baseline of the cross-morphology comparison: the same policy network, PPO and evaluation as SAIL, on the
env's own reward. Training uses the continuing form of the task (the episode goes on at the goal, as in AntMaze):
with a positive per-step reward, ending the episode on success would teach the policy to hover outside the
goal. Evaluation is on the standard, terminating task.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import torch

from xmorph.errors import XmorphError
from xmorph.evaluate import evaluate_policy
from xmorph.goals import flatten_goal_obs
from xmorph.registration import make_maze_env
from xmorph.rl.algorithm import OnPolicyAlgorithm, OnPolicyConfig, fit_inputs_on_random_policy
from xmorph.rl.ppo import ActorCritic, PolicyAverage, PPOConfig
from xmorph.rl.nets import adam


@dataclass
class DensePPOConfig(OnPolicyConfig):
    """PPO on a maze's dense reward."""

    morphology: str = "ant"
    """The body."""
    maze: str = "umaze"
    """The maze."""
    iterations: int = 488
    """PPO iterations (488 x 2048 steps: 1M env steps)."""
    init_log_std: float = -0.5
    """The policy's initial log-std."""
    min_log_std: float | None = float(np.log(0.05))
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(kl_coef=0.0))
    eval_every: int = 25
    checkpoint_every: int = 25


class PPO(OnPolicyAlgorithm):
    """PPO on the dense maze reward: ``PPO(morphology="ant", maze="umaze").learn(1_000_000)``."""

    config_class: ClassVar[type[DensePPOConfig]] = DensePPOConfig
    name: ClassVar[str] = "ppo"
    label: ClassVar[str] = "PPO"
    config: DensePPOConfig

    def run_name_parts(self) -> list[str]:
        return [self.name, self.config.morphology, self.config.maze]

    def _setup(self) -> None:
        cfg = self.config
        if cfg.ppo.average_decay:
            raise XmorphError("ppo.average_decay is for the imitation methods; PPO deploys its last policy")
        self.env = make_maze_env(cfg.morphology, cfg.maze, reward_type="dense", continuing_task=True)
        self.eval_env = make_maze_env(cfg.morphology, cfg.maze)
        cell = self.env.unwrapped.cell_size
        self.inputs = lambda obs: flatten_goal_obs(obs, cell)
        obs_dim = self.env.observation_space["observation"].shape[0] + 4
        self.ac = ActorCritic(obs_dim, self.env.action_space.shape[0], hidden=cfg.hidden, cell_size=cell,
                              init_log_std=cfg.init_log_std, value_hidden=cfg.value_hidden)
        self.optimizer = adam(self.ac.parameters(), lr=cfg.ppo.lr)
        self.deployed = PolicyAverage(self.ac.policy, 0.0)

    def _pretrain_stages(self) -> list[tuple[str, Callable[[], None]]]:
        return [("inputs", lambda: fit_inputs_on_random_policy(self.env, self.ac, self.inputs, self.config.seed))]

    def evaluate(self, policy: torch.nn.Module | None = None, episodes: int | None = None) -> dict[str, Any]:
        policy = self.deployed.policy if policy is None else policy
        result = evaluate_policy(policy.frozen_act(), self.eval_env, episodes=episodes or self.config.eval_episodes,
                                 progress=False, keep_trajectories=False)
        return {"success_rate": result.success_rate, "flip_rate": result.flip_rate}

    def _close(self) -> None:
        self.env.close()
        self.eval_env.close()

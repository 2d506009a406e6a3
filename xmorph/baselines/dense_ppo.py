"""Plain PPO on a maze's dense reward (gymnasium-robotics' exp(-distance to goal)): no demonstrations, no prior.

The baseline (c) of the cross-morphology comparison: the same policy network, PPO and evaluation as SAIL, on the
env's own reward. Training uses the continuing form of the task (the episode goes on at the goal, as in AntMaze):
with a positive per-step reward, ending the episode on success would teach the policy to hover outside the
goal. Evaluation is on the standard, terminating task.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from xmorph.evaluate import evaluate_policy
from xmorph.goals import flatten_goal_obs
from xmorph.registration import make_maze_env
from xmorph.rl.env_reward import fit_inputs_on_random_policy, train_on_env_reward
from xmorph.runs import Run
from xmorph.rl.ppo import ActorCritic, PPOConfig, RunConfig


@dataclass
class DensePPOConfig(RunConfig):
    morphology: str = "ant"
    maze: str = "umaze"
    steps: int = 1_000_000
    steps_per_iteration: int = 2048
    seed: int = 0
    hidden: tuple[int, ...] = (256, 256, 256)
    init_log_std: float = -0.5
    min_log_std: float | None = float(np.log(0.05))
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(kl_coef=0.0))
    eval_every: int = 25
    eval_episodes: int = 20
    checkpoint_every: int = 25
    torch_threads: int | None = None


def train_dense_ppo(cfg: DensePPOConfig, run_dir: str | Path, resume: bool = False, progress: bool = True) -> dict:
    """PPO on the dense maze reward into `run_dir` (resumable); returns the last logged metrics."""
    run = Run(run_dir, cfg.to_dict(), resume=resume)
    if resume:
        cfg = DensePPOConfig.from_dict(run.config)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed)
    env = make_maze_env(cfg.morphology, cfg.maze, reward_type="dense", continuing_task=True)
    eval_env = make_maze_env(cfg.morphology, cfg.maze)
    cell = env.unwrapped.cell_size
    inputs_of = lambda obs: flatten_goal_obs(obs, cell)  # noqa: E731
    obs_dim = env.observation_space["observation"].shape[0] + 4
    ac = ActorCritic(obs_dim, env.action_space.shape[0], hidden=cfg.hidden, cell_size=cell,
                     init_log_std=cfg.init_log_std)

    def evaluate() -> dict[str, float]:
        result = evaluate_policy(ac.policy.frozen_act(), eval_env, episodes=cfg.eval_episodes, progress=False,
                                 keep_trajectories=False)
        return {"success_rate": result.success_rate, "flip_rate": result.flip_rate}

    train_on_env_reward(run, cfg, env, ac, inputs_of, resume=resume,
                        start=lambda: fit_inputs_on_random_policy(env, ac, inputs_of, cfg.seed), evaluate=evaluate,
                        label=f"PPO {cfg.morphology} {cfg.maze}", postfix="success_rate", progress=progress)
    last = run.metrics()[-1]
    run.close()
    env.close()
    eval_env.close()
    return last

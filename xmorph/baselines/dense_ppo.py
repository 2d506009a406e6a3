"""Plain PPO on a maze's dense reward (gymnasium-robotics' exp(-distance to goal)): no demonstrations, no prior.

The baseline (c) of the cross-morphology comparison: the same policy network, PPO and evaluation as SAIL, on the
env's own reward. Training uses the continuing form of the task (the episode goes on at the goal, as in AntMaze):
with a positive per-step reward, ending the episode on success would teach the policy to hover outside the
goal. Evaluation is on the standard, terminating task.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from xmorph.evaluate import evaluate_policy
from xmorph.policy import flatten_goal_obs, policy_entry
from xmorph.registration import make_maze_env
from xmorph.runs import Run
from xmorph.sail.ppo import ActorCritic, PPOConfig, RunConfig
from xmorph.sail.rollout import collect, reinforce_on_env_reward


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
    optimizer = torch.optim.Adam(ac.parameters(), lr=cfg.ppo.lr)
    iteration, env_steps = 0, 0
    state = run.load_checkpoint() if resume else None
    if state is not None:
        ac.load_state_dict(state["actor_critic"])
        optimizer.load_state_dict(state["optimizer"])
        iteration, env_steps = state["iteration"], state["env_steps"]
        run.truncate_metrics(iteration)
    else:  # input statistics of a short random-policy run, as the controller does
        probe = collect(env, ac.policy, 2048, np.random.default_rng([cfg.seed, 9]), inputs_of)
        ac.policy.normalizer.fit(probe.obs)
    total = cfg.steps // cfg.steps_per_iteration
    bar = tqdm(total=total, initial=iteration, desc=f"PPO {cfg.morphology} {cfg.maze}", unit="it",
               disable=not progress)
    while iteration < total:
        iteration += 1
        start = time.perf_counter()
        rng = np.random.default_rng([cfg.seed, 2, iteration])
        gen = torch.Generator().manual_seed(int(np.random.SeedSequence([cfg.seed, 3, iteration]).generate_state(1)[0]))
        r, stats = reinforce_on_env_reward(env, ac, optimizer, cfg.ppo, cfg.steps_per_iteration, rng, gen,
                                           inputs_of, cfg.min_log_std)
        env_steps += cfg.steps_per_iteration
        metrics = {"env_steps": env_steps, "reward_per_step": float(r.rewards.mean()),
                   "iteration_seconds": time.perf_counter() - start, **stats}
        if iteration % cfg.eval_every == 0 or iteration == total:
            result = evaluate_policy(ac.policy.frozen_act(), eval_env, episodes=cfg.eval_episodes, progress=False,
                                     keep_trajectories=False)
            metrics.update({"eval/success_rate": result.success_rate, "eval/flip_rate": result.flip_rate})
        run.log(iteration, **metrics)
        if iteration % cfg.checkpoint_every == 0 or iteration == total:
            run.save_checkpoint({"policy": policy_entry(ac.policy), "actor_critic": ac.state_dict(),
                                 "optimizer": optimizer.state_dict(), "iteration": iteration,
                                 "env_steps": env_steps}, step=iteration)
        bar.update(1)
        bar.set_postfix(reward=f"{metrics['reward_per_step']:.3f}", success=metrics.get("eval/success_rate", "-"))
    bar.close()
    last = run.metrics()[-1]
    run.close()
    env.close()
    eval_env.close()
    return last

"""A body's goal-conditioned controller g_m(s, subgoal) -> a: walking to a nearby point of the goal space.

When the expert is another body (a point mass teaching an ant) there are no expert actions to learn an inverse
model from, so the imitator learns, from its own experience only, to reach subgoals a short distance away. It
belongs to the morphology, not to a maze: it is trained once (in an open arena, then among walls) and reused in
every maze.

Recipe: PPO (xmorph's, without a prior; `xmorph.rl`) in the `arena` maze on `SubgoalTask`: a random subgoal 0.25
to 1 cell away in a random direction; reward = progress towards it (cells) times `progress_scale`, a bonus when it is
reached (and a new subgoal is drawn from there), a small bonus per upright step, a small control cost, and a
penalty when the body flips, which also ends the episode. The policy sees the body's observation and the
relative subgoal vector in cells. Subgoals lie in line of sight, so the same task also trains among walls
(`maze='medium'`: the ant's third stage).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from xmorph.policy import GaussianMLPPolicy, load_policy_module, relative_goal_obs, save_policy
from xmorph.registration import make_maze_env
from xmorph.rl import fit_inputs_on_random_policy, train_on_env_reward
from xmorph.runs import Run
from xmorph.sail.ppo import ActorCritic, PPOConfig, RunConfig


class SubgoalTask(gym.Wrapper):
    """Replaces the maze's goal by nearby random subgoals; ``desired_goal`` is the current subgoal (metres)."""

    def __init__(self, env: gym.Env, subgoal_min: float = 0.25, subgoal_max: float = 1.0,
                 reach_radius: float = 0.15, progress_scale: float = 10.0, reach_bonus: float = 1.0,
                 ctrl_cost: float = 0.01, flip_penalty: float = 2.0, alive_bonus: float = 0.05):
        super().__init__(env)
        self.maze_env = env.unwrapped
        self.cell = self.maze_env.cell_size
        self.subgoal_min, self.subgoal_max = subgoal_min, subgoal_max
        self.reach_radius, self.progress_scale, self.reach_bonus = reach_radius, progress_scale, reach_bonus
        self.ctrl_cost, self.flip_penalty, self.alive_bonus = ctrl_cost, flip_penalty, alive_bonus
        self.subgoal = np.zeros(2)
        self._distance = 0.0
        self.reached = 0

    def _draw(self, position: np.ndarray) -> None:
        """A subgoal `subgoal_min`..`subgoal_max` cells away, in line of sight on free floor: every point of the
        way there is 0.2 cells clear of walls, so that in a maze with walls (not only the open arena) every
        subgoal can be walked to straight, as a state predictor's subgoals along a corridor can."""
        maze = self.maze_env.maze_spec
        here = position / self.cell
        margins = ((0.2, 0), (-0.2, 0), (0, 0.2), (0, -0.2))
        for _ in range(100):
            angle = self.np_random.uniform(0, 2 * np.pi)
            r = self.np_random.uniform(self.subgoal_min, self.subgoal_max)
            goal = here + r * np.array([np.cos(angle), np.sin(angle)])
            way = [here + t * (goal - here) for t in np.linspace(0.25, 1.0, 4)]
            if all(maze.is_free(maze.cell_of(p + d)) for p in way for d in margins):
                break
        self.subgoal = goal * self.cell
        self._distance = float(np.linalg.norm(goal - here))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.reached = 0
        self._draw(obs["achieved_goal"])
        obs["desired_goal"] = self.subgoal.copy()
        return obs, info

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        here = obs["achieved_goal"]
        distance = float(np.linalg.norm(self.subgoal - here)) / self.cell
        reward = (self.progress_scale * (self._distance - distance) + self.alive_bonus
                  - self.ctrl_cost * float(np.square(action).sum()))
        self._distance = distance
        if distance < self.reach_radius:
            reward += self.reach_bonus
            self.reached += 1
            self._draw(here)
        if info["flipped"]:
            reward -= self.flip_penalty
        obs["desired_goal"] = self.subgoal.copy()
        info = {**info, "success": self.reached > 0, "subgoals_reached": self.reached}
        return obs, reward, terminated, truncated, info


@dataclass
class ControllerConfig(RunConfig):
    morphology: str = "ant"
    maze: str = "arena"
    steps: int = 2_000_000
    steps_per_iteration: int = 4096
    seed: int = 0
    subgoal_min: float = 0.25
    subgoal_max: float = 1.0
    reach_radius: float = 0.15
    progress_scale: float = 10.0
    reach_bonus: float = 1.0
    ctrl_cost: float = 0.01
    flip_penalty: float = 2.0
    alive_bonus: float = 0.05
    """Per step upright: without it a body paying control costs would rather flip and end the episode."""
    hidden: tuple[int, ...] = (256, 256)
    init_log_std: float = -0.5
    min_log_std: float | None = None
    """Floor of the policy's log-std: without one PPO shrinks the std until exploration stops (the first ant
    controller's std fell from 0.6 to 0.02 and its reach rate stopped improving after 1.5M steps)."""
    init_from: str | None = None
    """A controller run's checkpoint (or a saved controller) to start from: refine a shipped controller on a
    new task setting instead of learning to walk again. A run checkpoint brings its env-step count along; a
    saved controller (controller.pt) does not, so add the steps in its controller.json when reporting a total."""
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(kl_coef=0.0, minibatch_size=256, lr=3e-4))
    eval_every: int = 20
    eval_episodes: int = 30
    checkpoint_every: int = 10
    torch_threads: int | None = None


def make_task(cfg: ControllerConfig) -> SubgoalTask:
    env = make_maze_env(cfg.morphology, cfg.maze, continuing_task=True)
    return SubgoalTask(env, cfg.subgoal_min, cfg.subgoal_max, cfg.reach_radius, cfg.progress_scale,
                       cfg.reach_bonus, cfg.ctrl_cost, cfg.flip_penalty, cfg.alive_bonus)


def reach_accuracy(policy: GaussianMLPPolicy, cfg: ControllerConfig, episodes: int = 50, distance: float = 1.0,
                   max_steps: int = 100, seed: int = 10_000) -> dict[str, float]:
    """Fraction of subgoals `distance` cells away reached (within `reach_radius`) in `max_steps` steps."""
    env = make_task(dataclasses.replace(cfg, subgoal_min=distance, subgoal_max=distance))
    reached, steps, flips, final = 0, [], 0, []
    act = policy.frozen_act()
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        for t in range(max_steps):
            obs, _, terminated, truncated, info = env.step(act(obs))
            if info["subgoals_reached"] > 0:
                reached += 1
                steps.append(t + 1)
                break
            if terminated or truncated:
                flips += int(info["flipped"])
                break
        else:
            final.append(env._distance)
    env.close()
    return {"reach_rate": reached / episodes, "mean_steps": float(np.mean(steps)) if steps else None,
            "flip_rate": flips / episodes, "subgoal_distance_cells": distance, "max_steps": max_steps,
            "mean_final_distance_unreached": float(np.mean(final)) if final else None}


def train_controller(cfg: ControllerConfig, run_dir: str | Path, resume: bool = False,
                     progress: bool = True) -> GaussianMLPPolicy:
    """PPO on `SubgoalTask`; checkpoints in `run_dir`, resumable. Returns the trained policy."""
    run = Run(run_dir, cfg.to_dict(), resume=resume)
    if resume:
        cfg = ControllerConfig.from_dict(run.config)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed)
    env = make_task(cfg)
    cell = env.cell
    obs_dim = env.observation_space["observation"].shape[0] + 2
    act_dim = env.action_space.shape[0]
    ac = ActorCritic(obs_dim, act_dim, hidden=cfg.hidden, cell_size=cell, init_log_std=cfg.init_log_std,
                     goal_input="relative")
    inputs_of = lambda o: relative_goal_obs(o, cell)  # noqa: E731

    def start() -> None:
        if cfg.init_from:
            _warm_start(ac, cfg.init_from)
        else:
            fit_inputs_on_random_policy(env, ac, inputs_of, cfg.seed)

    def rollout_metrics(r) -> dict[str, float]:
        return {"flips_per_episode": float(r.terminated.sum()) / max(int(r.episode_end.sum()), 1),
                "policy_std": float(ac.policy.log_std.exp().mean().detach())}

    train_on_env_reward(run, cfg, env, ac, inputs_of, resume=resume, start=start,
                        evaluate=lambda: reach_accuracy(ac.policy, cfg, cfg.eval_episodes),
                        label=f"{cfg.morphology} controller", postfix="reach_rate",
                        rollout_metrics=rollout_metrics, progress=progress)
    run.close()
    env.close()
    return ac.policy


def _warm_start(ac: ActorCritic, path: str | Path) -> None:
    """Weights of an earlier controller: the whole actor-critic from a run checkpoint, else only the policy."""
    state = torch.load(path, map_location="cpu", weights_only=False)
    if isinstance(state, dict) and "actor_critic" in state:
        ac.load_state_dict(state["actor_critic"])
    else:
        ac.policy.load_state_dict(load_policy_module(path).state_dict())


def ship(policy: GaussianMLPPolicy, cfg: ControllerConfig, folder: str | Path, info: dict[str, Any]) -> Path:
    """Write the controller beside its morphology: controller.pt and controller.json (how it was made)."""
    folder = Path(folder)
    path = save_policy(policy, folder / "controller.pt")
    (folder / "controller.json").write_text(json.dumps({"config": cfg.to_dict(), **info}, indent=2) + "\n")
    return path


def load_controller(path: str | Path) -> GaussianMLPPolicy:
    return load_policy_module(path)

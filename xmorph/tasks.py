"""The imitator's task as SAIL sees it: its env, what the policy observes, the body's state, and the score.

Two kinds share one interface, so that one SAIL trainer serves both:

- `MazeTask`: any body in any maze (`xmorph.maze_env.MazeEnv`, goal-dict observations). The policy sees
  [observation, position/cell, goal/cell]; the body's state is [x, y (metres), observation]; the score is the
  success rate. Goal space: (x, y) in cells, shared with other bodies.
- `GymTask`: a body's standard Gymnasium task (``Ant-v5``, ``Swimmer-v5``: the dynamics-mismatch suite), run on
  the body's own compiled XML. Flat observations: the policy sees the observation, the state is the
  observation, the score is the return. No goal space: expert and imitator must observe alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from xmorph.config import Config, ConfigError
from xmorph.demos import body_states, collect_demonstrations, load_demos
from xmorph.errors import XmorphError
from xmorph.evaluate import evaluate_policy
from xmorph.experts import make_expert
from xmorph.goals import flatten_goal_obs
from xmorph.maze import get_maze
from xmorph.maze_env import SUCCESS_RADIUS
from xmorph.morphology import get_morphology
from xmorph.registration import make_maze_env, make_task_env


class MazeTask:
    kind = "maze"
    goal_input = "absolute"

    def __init__(self, body: str, maze: str, eval_envs: int = 1):
        self.body, self.maze = body, maze
        self.env = make_maze_env(body, maze)
        self.eval_envs = [make_maze_env(body, maze) for _ in range(max(1, eval_envs))]
        """Evaluation episodes run on these in parallel threads (`evaluate_policy`)."""
        self.eval_env = self.eval_envs[0]
        maze_env = self.env.unwrapped
        self.cell_size = maze_env.cell_size
        self.goal_in_obs = maze_env.morphology.goal_in_observation
        self.time_limit = self.env.spec.max_episode_steps
        body_obs = self.env.observation_space["observation"].shape[0]
        self.obs_dim = body_obs + 4
        self.state_dim = body_obs + (0 if self.goal_in_obs else 2)
        self.act_dim = self.env.action_space.shape[0]

    def inputs(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return flatten_goal_obs(obs, self.cell_size)

    def state(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return body_states(obs["observation"], obs["achieved_goal"], self.goal_in_obs)

    def states_from_inputs(self, inputs: np.ndarray) -> np.ndarray:
        """Body states recovered from policy inputs [observation, position/cell, goal/cell]."""
        d = self.obs_dim - 4
        return body_states(inputs[:, :d], inputs[:, d:d + 2] * self.cell_size, self.goal_in_obs)

    def goals_from_inputs(self, inputs):
        """The goal (cells) in policy inputs."""
        return inputs[:, -2:]

    def evaluate(self, policy: Callable, episodes: int) -> dict[str, Any]:
        result = evaluate_policy(policy, self.eval_envs, episodes=episodes, progress=False, keep_trajectories=False)
        return {"success_rate": result.success_rate, "goal_cell_rate": result.goal_cell_rate,
                "mean_return": result.mean_return, "flip_rate": result.flip_rate, "timeout_rate": result.timeout_rate}

    def close(self) -> None:
        self.env.close()
        for env in self.eval_envs:
            env.close()


def upside_down_test(env: gym.Env, body: str) -> Callable[[], bool] | None:
    """``upside_down()`` for `env`'s simulation of the morphology `body`, or None when it names no `upright`
    body (`Morphology.upside_down_test`, MazeEnv's flip test)."""

    return get_morphology(body).upside_down_test(env.unwrapped.model, env.unwrapped.data)


class EndOnFlip(gym.Wrapper):
    """Ends an episode as a failure (terminated, ``info["flipped"]``) once the body turns upside down.

    Gymnasium's Ant-v5 goes on after a flip with an ant that cannot right itself: the rest of the episode only
    teaches what the flipped body sees. Ending the episode there is the early termination that motion
    imitation uses for a fallen character (Peng et al. 2018, DeepMimic); SAIL's absorbing failures then count
    the flip's reward for ever after. For training only: scores are taken on the standard task."""

    def __init__(self, env: gym.Env, body: str):
        super().__init__(env)
        self._upside_down = upside_down_test(env, body)
        if self._upside_down is None:
            raise XmorphError(f"end_on_flip needs a morphology with an upright part; {body!r} names none "
                              f"(field 'upright: {{body: ..., min: ...}}')")

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if not terminated and self._upside_down():
            terminated, info = True, {**info, "flipped": True}
        return obs, reward, terminated, truncated, info


class GymTask:
    kind = "gym"
    goal_input = "flat"
    cell_size = 1.0
    goal_in_obs = True

    def __init__(self, body: str, end_on_flip: bool = False):
        self.body = body
        self.env = make_task_env(body)
        if end_on_flip:  # the training env only: the score is the standard task's
            self.env = EndOnFlip(self.env, body)
        self.eval_env = make_task_env(body)
        if not isinstance(self.env.observation_space, gym.spaces.Box):
            raise XmorphError(f"{self.env.spec.id}: a GymTask needs flat (Box) observations")
        self.time_limit = self.env.spec.max_episode_steps
        self.obs_dim = self.env.observation_space.shape[0]
        self.act_dim = self.env.action_space.shape[0]
        self.state_dim = get_morphology(body).state_dims(self.obs_dim)

    def inputs(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs, dtype=np.float64)

    def state(self, obs: np.ndarray) -> np.ndarray:
        """The body's state: the observation's first `state_dim` entries (the policy sees all of them)."""
        return np.asarray(obs, dtype=np.float64)[..., :self.state_dim]

    def states_from_inputs(self, inputs: np.ndarray) -> np.ndarray:
        return inputs[..., :self.state_dim]

    def goals_from_inputs(self, inputs):
        raise XmorphError("a Gymnasium task has no goal: use a predictor without goal conditioning")

    def evaluate(self, policy: Callable, episodes: int, seed: int = 10_000) -> dict[str, Any]:
        """Mean and spread of the undiscounted return over seeded episodes, and how episodes failed: the share
        the task ended before its time limit (Ant-v5: the torso left 0.2-1.0 m) and, for a body with an
        `upright` part, the share in which it turned upside down (Ant-v5 goes on after a flip, with an ant
        that cannot right itself)."""
        upside_down = upside_down_test(self.eval_env, self.body)
        returns, lengths, ended, flips = [], [], [], []
        for k in range(episodes):
            obs, _ = self.eval_env.reset(seed=seed + k)
            total, steps, done, flipped = 0.0, 0, False, False
            while not done:
                obs, reward, terminated, truncated, _ = self.eval_env.step(policy(obs))
                total, steps, done = total + float(reward), steps + 1, terminated or truncated
                flipped = flipped or (upside_down is not None and upside_down())
            returns.append(total)
            lengths.append(steps)
            ended.append(bool(terminated))
            flips.append(flipped)
        result = {"mean_return": float(np.mean(returns)), "std_return": float(np.std(returns)),
                  "mean_length": float(np.mean(lengths)), "terminated_rate": float(np.mean(ended))}
        if upside_down is not None:
            result["flip_rate"] = float(np.mean(flips))
        return result

    def close(self) -> None:
        self.env.close()
        self.eval_env.close()


def make_task(body: str, maze: str | None, end_on_flip: bool = False, eval_envs: int = 1) -> MazeTask | GymTask:
    """A maze task when a maze is named, else the body's standard Gymnasium task; `end_on_flip` ends a
    standard task's training episodes at a flip (`EndOnFlip`; a maze ends them there already). A maze task
    evaluates on `eval_envs` envs at once."""
    return MazeTask(body, maze, eval_envs) if maze else GymTask(body, end_on_flip=end_on_flip)


@dataclass
class ImitationSetup(Config):
    """Who imitates whom, where, from which demonstrations: the fields every imitation method's config has."""

    expert: str = "point"
    """The demonstrating morphology."""
    imitator: str = "point"
    """The imitating morphology."""
    maze: str | None = "umaze"
    """The maze, or None for the imitator's standard Gymnasium task (e.g. Ant-v5), which needs `demos`."""
    demos: str | None = None
    """A Minari dataset (folder or id); None generates `num_demos` scripted demonstrations in the maze."""
    num_demos: int = 50
    """Scripted demonstrations to generate when `demos` is None."""
    demo_noise: float = 0.1
    """Std of the scripted expert's Gaussian action noise."""

    bounds = {"demo_noise": ">= 0"}

    def __post_init__(self):
        super().__post_init__()
        if self.demos is None and self.num_demos < 1:
            raise ConfigError(f"num_demos must be at least 1 to generate demonstrations, got {self.num_demos}")

    def demonstrations(self, seed: int) -> list:
        """The expert's demonstrations for this setup (`expert_demonstrations`)."""
        return expert_demonstrations(self.expert, self.imitator, self.maze, self.demos, self.num_demos,
                                     self.demo_noise, seed)


def expert_demonstrations(expert: str, imitator: str, maze: str | None, demos: str | None, num_demos: int,
                          noise: float, seed: int) -> list:
    """The expert's demonstrations: a Minari dataset (`demos`), or `num_demos` episodes of the scripted expert
    in the maze. Another body's generated demonstrations end where the imitator's task would: within the
    imitator's success radius measured in goal-space cells (the point's 0.45 m is 0.45 cells, the ant's 0.45 m
    0.11 cells)."""

    if demos:
        return load_demos(demos, expert=expert, flat=not maze, maze=maze)
    if not maze:
        raise XmorphError("a Gymnasium task needs demonstrations: pass a Minari dataset")
    radius = SUCCESS_RADIUS
    if expert != imitator:
        radius *= (get_maze(maze).cell_size_for(get_morphology(expert))
                   / get_maze(maze).cell_size_for(get_morphology(imitator)))
    env = make_maze_env(expert, maze, success_radius=radius)
    trajectories = collect_demonstrations(env, make_expert(expert, env, noise=noise, seed=seed), num_demos,
                                          seed=seed, progress=False)
    env.close()
    return trajectories

"""A body's goal-conditioned controller g_m(s, subgoal) -> a: walking to a nearby point of the goal space.

When the expert is another body (a point mass teaching an ant) there are no expert actions to learn an inverse
model from, so the imitator learns, from its own experience only, to reach subgoals a short distance away. It
belongs to the morphology, not to a maze: it is trained once (in an open arena, then among walls) and reused in
every maze.

Recipe: PPO (xmorph's, without a prior; `GoalController`) in the `arena` maze on `SubgoalTask`: a random subgoal 0.25
to 1 cell away in a random direction; reward = progress towards it (cells) times `progress_scale`, a bonus when it is
reached (and a new subgoal is drawn from there), a small bonus per upright step, a small control cost, and a
penalty when the body flips, which also ends the episode. The policy sees the body's observation and the
relative subgoal vector in cells. Subgoals lie in line of sight, so the same task also trains among walls
(`maze='medium'`: the ant's third stage).

`PathTask` (``task='path'``) trains what SAIL asks of the controller: following a subgoal that stays a fixed
distance ahead along a path with turns (a state predictor's subgoals lie about 0.4 cells ahead of the body and
are never reached), paid for progress along the path. `path_following` measures it: falls and speed over long
walks.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch

from xmorph.config import ConfigError
from xmorph.errors import XmorphError
from xmorph.goals import relative_goal_obs
from xmorph.morphology import get_morphology
from xmorph.registration import make_maze_env
from xmorph.rl.algorithm import OnPolicyAlgorithm, OnPolicyConfig, fit_inputs_on_random_policy
from xmorph.rl.policy import GaussianMLPPolicy, load_policy_module, save_policy
from xmorph.rl.ppo import ActorCritic, PolicyAverage, PPOConfig
from xmorph.rl.rollout import Rollout
from xmorph.rl.nets import adam


class SubgoalTask(gym.Wrapper):
    """Replaces the maze's goal by nearby random subgoals; ``desired_goal`` is the current subgoal (metres)."""

    def __init__(self, env: gym.Env, subgoal_min: float = 0.25, subgoal_max: float = 1.0,
                 reach_radius: float = 0.15, progress_scale: float = 10.0, reach_bonus: float = 1.0,
                 ctrl_cost: float = 0.01, flip_penalty: float = 2.0, alive_bonus: float = 0.05,
                 tilt_cost: float = 0.0):
        super().__init__(env)
        self.maze_env = env.unwrapped
        self.cell = self.maze_env.cell_size
        self.subgoal_min, self.subgoal_max = subgoal_min, subgoal_max
        self.reach_radius, self.progress_scale, self.reach_bonus = reach_radius, progress_scale, reach_bonus
        self.ctrl_cost, self.flip_penalty, self.alive_bonus = ctrl_cost, flip_penalty, alive_bonus
        self.tilt_cost = tilt_penalty(self.maze_env, tilt_cost)
        self.subgoal = np.zeros(2)
        self._distance = 0.0
        self.reached = 0

    def _draw(self, position: np.ndarray) -> None:
        """A subgoal `subgoal_min`..`subgoal_max` cells away, in line of sight on free floor: every point of the
        way there is 0.2 cells clear of walls, so that in a maze with walls (not only the open arena) every
        subgoal can be walked to straight, as a state predictor's subgoals along a corridor can."""
        here = position / self.cell
        for _ in range(100):
            angle = self.np_random.uniform(0, 2 * np.pi)
            r = self.np_random.uniform(self.subgoal_min, self.subgoal_max)
            goal = here + r * np.array([np.cos(angle), np.sin(angle)])
            if in_line_of_sight(self.maze_env.maze_spec, here, goal):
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
        if self.tilt_cost is not None:
            reward -= self.tilt_cost()
        obs["desired_goal"] = self.subgoal.copy()
        info = {**info, "success": self.reached > 0, "subgoals_reached": self.reached}
        return obs, reward, terminated, truncated, info


def tilt_penalty(maze_env, tilt_cost: float) -> Callable[[], float] | None:
    """``tilt_cost() = tilt_cost * sin^2(tilt of the body's upright part)``, the orientation term of legged-robot
    rewards: it pays to stay level before a fall, where the flip penalty counts only the fall. None at 0."""
    if not tilt_cost:
        return None
    upright = maze_env.morphology.uprightness(maze_env.body_env.model, maze_env.body_env.data)
    if upright is None:
        raise XmorphError(f"tilt_cost needs a morphology with an upright part; {maze_env.morphology.name!r} "
                          f"names none (field 'upright: {{body: ..., min: ...}}')")

    def cost() -> float:
        up = upright()
        return tilt_cost * (1.0 - up * up if up > 0 else 1.0)
    return cost


def in_line_of_sight(maze, a: np.ndarray, b: np.ndarray) -> bool:
    """Every point of the way from `a` to `b` (cells) is 0.2 cells clear of walls."""
    margins = ((0.2, 0), (-0.2, 0), (0, 0.2), (0, -0.2))
    way = [a + t * (b - a) for t in np.linspace(0.25, 1.0, 4)]
    return all(maze.is_free(maze.cell_of(p + d)) for p in way for d in margins)


class PathTask(gym.Wrapper):
    """Follow a random path with turns: ``desired_goal`` is the point `ahead` cells further along the path than
    the body's projection on it (drawn per episode from `ahead_min`..`ahead_max`), so it is never reached, as
    a state predictor's subgoals are not. Segments are `segment_min`..`segment_max` cells long, each turning
    at most `turn_max` degrees from the last, in line of sight among the maze's walls (a dead end turns back).
    Reward = progress along the path (cells) times `progress_scale`, the alive bonus, the control cost, the
    flip penalty and the tilt cost of `SubgoalTask`. With `path_cells` a path ends after half to 1.5 times that
    many cells: the subgoal stops at its end, as SAIL's does at the goal, and reaching it (within
    `reach_radius`) pays `reach_bonus` and starts a new path there."""

    def __init__(self, env: gym.Env, ahead_min: float = 0.35, ahead_max: float = 0.5, segment_min: float = 0.5,
                 segment_max: float = 1.5, turn_max: float = 90.0, progress_scale: float = 10.0,
                 ctrl_cost: float = 0.01, flip_penalty: float = 2.0, alive_bonus: float = 0.05,
                 path_cells: float | None = None, reach_radius: float = 0.15, reach_bonus: float = 1.0,
                 tilt_cost: float = 0.0):
        super().__init__(env)
        self.maze_env = env.unwrapped
        self.cell = self.maze_env.cell_size
        self.ahead_min, self.ahead_max = ahead_min, ahead_max
        self.segment_min, self.segment_max, self.turn_max = segment_min, segment_max, turn_max
        self.progress_scale, self.ctrl_cost = progress_scale, ctrl_cost
        self.flip_penalty, self.alive_bonus = flip_penalty, alive_bonus
        self.tilt_cost = tilt_penalty(self.maze_env, tilt_cost)
        self.path_cells, self.reach_radius, self.reach_bonus = path_cells, reach_radius, reach_bonus
        self._end = np.inf
        self.waypoints: list[np.ndarray] = []
        self._lengths: list[float] = []
        self.ahead, self.progress, self._segment, self.reached = 0.0, 0.0, 0, 0
        self._heading = 0.0

    @property
    def _complete(self) -> bool:
        return sum(self._lengths) >= self._end - 1e-9

    def _extend(self) -> None:
        """Append a waypoint: a turn of at most `turn_max` degrees in line of sight; any direction after 50
        failed draws; back the way it came if none is clear. The last segment stops at the path's end."""
        last = self.waypoints[-1]
        for attempt in range(100):
            turn = self.turn_max if attempt < 50 else 180.0
            angle = self._heading + np.radians(self.np_random.uniform(-turn, turn))
            length = min(self.np_random.uniform(self.segment_min, self.segment_max), self._end - sum(self._lengths))
            point = last + length * np.array([np.cos(angle), np.sin(angle)])
            if in_line_of_sight(self.maze_env.maze_spec, last, point):
                break
        else:
            if len(self.waypoints) > 1:
                point, angle = self.waypoints[-2], self._heading + np.pi
        self.waypoints.append(point)
        self._lengths.append(float(np.linalg.norm(point - last)))
        self._heading = float(angle)

    def _point_at(self, arc: float) -> np.ndarray:
        """The path's point `arc` cells from its start (extending the path as needed)."""
        i = self._segment
        left = arc - sum(self._lengths[:i])
        while True:
            while i >= len(self._lengths):
                if self._complete:
                    return self.waypoints[-1]
                self._extend()
            if left <= self._lengths[i]:
                a, b = self.waypoints[i], self.waypoints[i + 1]
                return a + (b - a) * (left / self._lengths[i] if self._lengths[i] > 0 else 0.0)
            left -= self._lengths[i]
            i += 1

    def _project(self, here: np.ndarray) -> float:
        """Arc length of the body's projection on the current segment; moves on to the next segment once past
        this one's end (never back)."""
        while True:
            while self._segment >= len(self._lengths):
                if self._complete:
                    return sum(self._lengths)
                self._extend()
            a, b = self.waypoints[self._segment], self.waypoints[self._segment + 1]
            length = self._lengths[self._segment]
            t = float((here - a) @ (b - a)) / length ** 2 if length > 0 else 1.0
            if t < 1.0:
                return sum(self._lengths[:self._segment]) + max(t, 0.0) * length
            self._segment += 1

    def _subgoal(self) -> np.ndarray:
        return self._point_at(self.progress + self.ahead) * self.cell

    def _new_path(self, here: np.ndarray, heading: float) -> None:
        self.waypoints, self._lengths = [here], []
        self._heading, self._segment, self.progress = heading, 0, 0.0
        if self.path_cells is not None:
            self._end = float(self.np_random.uniform(0.5, 1.5) * self.path_cells)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._new_path(obs["achieved_goal"] / self.cell, float(self.np_random.uniform(0, 2 * np.pi)))
        self.ahead = float(self.np_random.uniform(self.ahead_min, self.ahead_max))
        self.reached = 0
        obs["desired_goal"] = self._subgoal()
        return obs, info

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        progress = self._project(obs["achieved_goal"] / self.cell)
        reward = (self.progress_scale * (progress - self.progress) + self.alive_bonus
                  - self.ctrl_cost * float(np.square(action).sum()))
        self.progress = progress
        here = obs["achieved_goal"] / self.cell
        if self._complete and np.linalg.norm(here - self.waypoints[-1]) < self.reach_radius:
            reward += self.reach_bonus
            self.reached += 1
            self._new_path(here, self._heading)
        if info["flipped"]:
            reward -= self.flip_penalty
        if self.tilt_cost is not None:
            reward -= self.tilt_cost()
        obs["desired_goal"] = self._subgoal()
        return obs, reward, terminated, truncated, {**info, "path_progress": progress, "paths_done": self.reached}


@dataclass
class ControllerConfig(OnPolicyConfig):
    """A goal-conditioned controller's training: the task (`SubgoalTask` or `PathTask`), its reward, PPO."""

    morphology: str = "ant"
    """The body the controller drives."""
    maze: str = "arena"
    """Where subgoals are drawn (in line of sight, on free floor): the open arena, or a maze with walls."""
    iterations: int = 488
    """PPO iterations (488 x 4096 steps: 2M env steps)."""
    steps_per_iteration: int = 4096
    num_envs: int = 2
    """Envs collecting an iteration at once (blocks of 2048 steps in parallel threads)."""
    subgoal_min: float = 0.25
    """Nearest subgoal, cells."""
    subgoal_max: float = 1.0
    """Farthest subgoal, cells."""
    reach_radius: float = 0.15
    """A subgoal counts as reached within this many cells."""
    progress_scale: float = 10.0
    """Reward per cell of progress towards the subgoal (or along the path)."""
    reach_bonus: float = 1.0
    """Reward for reaching a subgoal (the end of a path)."""
    ctrl_cost: float = 0.01
    """Control cost per step, times |a|^2."""
    flip_penalty: float = 2.0
    """Penalty when the body flips, which also ends the episode."""
    alive_bonus: float = 0.05
    """Reward per step upright: without it a body paying control costs would rather flip and end the episode."""
    tilt_cost: float = 0.0
    """Cost per step times sin^2 of the upright part's tilt (`tilt_penalty`; 0: none)."""
    task: str = "reach"
    """'reach' (`SubgoalTask`: subgoals to reach, one after another) or 'path' (`PathTask`: a subgoal kept
    `ahead_min`..`ahead_max` cells ahead along a path with turns, as SAIL's subgoals are)."""
    ahead_min: float = 0.35
    ahead_max: float = 0.5
    segment_min: float = 0.5
    segment_max: float = 1.5
    turn_max: float = 90.0
    path_cells: float | None = None
    """Paths end after half to 1.5 times this many cells and their end is to be reached; None: endless."""
    hidden: tuple[int, ...] = (256, 256)
    value_hidden: tuple[int, ...] | None = (64, 64)
    """The value network's hidden widths (None: `hidden`'s). It only scores returns for PPO, and a narrower one
    than the policy's makes PPO's updates much cheaper (docs/why-defaults.md)."""
    init_log_std: float = -0.5
    """The policy's initial log-std."""
    init_from: str | None = None
    """A controller run's checkpoint (or a saved controller.pt) to start from instead of learning to walk again."""
    action_gain: float | None = None
    """The gain on the policy's actions (None: `init_from`'s own gain, else 1)."""
    ppo: PPOConfig = field(default_factory=lambda: PPOConfig(kl_coef=0.0, minibatch_size=512, lr=3e-4))
    """PPO without a prior; minibatches of 512, half the steps of 256 for as much learning per env step
    (docs/why-defaults.md)."""
    eval_every: int = 20
    eval_episodes: int = 30

    bounds = {"subgoal_min": "> 0", "subgoal_max": "> 0", "reach_radius": "> 0", "ctrl_cost": ">= 0",
              "flip_penalty": ">= 0", "tilt_cost": ">= 0", "ahead_min": "> 0", "ahead_max": "> 0", "segment_min": "> 0",
              "segment_max": "> 0", "turn_max": "[0, 180]", "path_cells": "> 0", "action_gain": "> 0"}

    def __post_init__(self):
        super().__post_init__()
        for low, high in (("subgoal_min", "subgoal_max"), ("ahead_min", "ahead_max"), ("segment_min", "segment_max")):
            if getattr(self, low) > getattr(self, high):
                raise ConfigError(f"{low} ({getattr(self, low)}) must not exceed {high} ({getattr(self, high)})")


def make_controller_task(cfg: ControllerConfig) -> SubgoalTask | PathTask:
    """The controller's training task: the maze env in its continuing form, wrapped in `SubgoalTask` or `PathTask`."""
    env = make_maze_env(cfg.morphology, cfg.maze, continuing_task=True)
    if cfg.task == "path":
        return PathTask(env, cfg.ahead_min, cfg.ahead_max, cfg.segment_min, cfg.segment_max, cfg.turn_max,
                        cfg.progress_scale, cfg.ctrl_cost, cfg.flip_penalty, cfg.alive_bonus, cfg.path_cells,
                        cfg.reach_radius, cfg.reach_bonus, cfg.tilt_cost)
    if cfg.task != "reach":
        raise XmorphError(f"controller task {cfg.task!r}: expected 'reach' or 'path'")
    return SubgoalTask(env, cfg.subgoal_min, cfg.subgoal_max, cfg.reach_radius, cfg.progress_scale,
                       cfg.reach_bonus, cfg.ctrl_cost, cfg.flip_penalty, cfg.alive_bonus, cfg.tilt_cost)


def reach_accuracy(policy: GaussianMLPPolicy, cfg: ControllerConfig, episodes: int = 50, distance: float = 1.0,
                   max_steps: int = 100, seed: int = 10_000) -> dict[str, float]:
    """Fraction of subgoals `distance` cells away reached (within `reach_radius`) in `max_steps` steps: always
    `SubgoalTask`'s subgoals, whichever task `cfg` trained on."""
    env = make_controller_task(dataclasses.replace(cfg, task="reach", subgoal_min=distance, subgoal_max=distance))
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


def path_following(policy: GaussianMLPPolicy, cfg: ControllerConfig, episodes: int = 10, steps: int = 600,
                   ahead: float = 0.45, seed: int = 20_000) -> dict[str, float]:
    """Long walks along `PathTask`'s random paths with the subgoal `ahead` cells ahead (what SAIL's subgoals
    ask): the fraction of walks that end in a fall, and the speed along the path (cells per step)."""
    env = make_controller_task(dataclasses.replace(cfg, task="path", ahead_min=ahead, ahead_max=ahead, path_cells=None))
    falls, speeds = 0, []
    act = policy.frozen_act()
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        walked = 0
        while walked < steps:
            obs, _, terminated, truncated, info = env.step(act(obs))
            walked += 1
            if terminated or truncated:
                falls += int(info["flipped"])
                break
        speeds.append(env.progress / walked)
    env.close()
    return {"fall_rate": falls / episodes, "cells_per_step": float(np.mean(speeds)), "walks": episodes, "steps": steps,
            "ahead_cells": ahead, "turn_max": cfg.turn_max, "maze": cfg.maze}


class GoalController(OnPolicyAlgorithm):
    """PPO on `SubgoalTask` or `PathTask`: a body learns, from its own experience only, to walk to nearby
    points of the goal space. ``GoalController(morphology="ant").learn(2_000_000)``."""

    config_class: ClassVar[type[ControllerConfig]] = ControllerConfig
    name: ClassVar[str] = "controller"
    label: ClassVar[str] = "controller"
    config: ControllerConfig

    def run_name_parts(self) -> list[str]:
        return [self.name, self.config.morphology]

    def _setup(self) -> None:
        cfg = self.config
        if cfg.ppo.average_decay:
            raise XmorphError("ppo.average_decay is for the imitation methods; a controller deploys its last policy")
        self.postfix = "fall_rate" if cfg.task == "path" else "reach_rate"
        self.env = make_controller_task(cfg)
        cell = self.env.cell
        obs_dim = self.env.observation_space["observation"].shape[0] + 2
        self.ac = ActorCritic(obs_dim, self.env.action_space.shape[0], hidden=cfg.hidden, cell_size=cell,
                              init_log_std=cfg.init_log_std, goal_input="relative", value_hidden=cfg.value_hidden)
        self.inputs = lambda obs: relative_goal_obs(obs, cell)
        # the gain is no weight: a resumed run gets it here, not from its checkpoint
        gain = cfg.action_gain if cfg.action_gain is not None else _action_gain(cfg.init_from) if cfg.init_from \
            else None
        if gain is not None:
            self.ac.policy.with_gain(gain)
        self.optimizer = adam(self.ac.parameters(), lr=cfg.ppo.lr)
        self.deployed = PolicyAverage(self.ac.policy, 0.0)

    def _pretrain_stages(self) -> list[tuple[str, Callable[[], None]]]:
        if self.config.init_from:
            return [("warm_start", lambda: _warm_start(self.ac, self.config.init_from))]
        return [("inputs", lambda: fit_inputs_on_random_policy(self.env, self.ac, self.inputs, self.config.seed))]

    def _make_env(self):
        return make_controller_task(self.config)

    def _rollout_metrics(self, rollout: Rollout) -> dict[str, float]:
        return {"flips_per_episode": float(rollout.terminated.sum()) / max(int(rollout.episode_end.sum()), 1),
                "policy_std": float(self.ac.policy.log_std.exp().mean().detach())}

    def evaluate(self, policy: torch.nn.Module | None = None, episodes: int | None = None) -> dict[str, Any]:
        return evaluation(self.deployed.policy if policy is None else policy, self.config)

    def _close(self) -> None:
        self.env.close()


def shipped_controller(morphology: str) -> Path | None:
    """The controller shipped beside a morphology's YAML, ``<folder>/<name>/controller.pt``, if any."""
    morph = get_morphology(morphology)
    if morph.source.startswith("<"):
        return None
    path = Path(morph.source).parent / morph.name / "controller.pt"
    return path if path.is_file() else None


def adaptation_config(morphology: str, seed: int = 0, torch_threads: int | None = 1,
                      flip_penalty: float | None = None) -> ControllerConfig | None:
    """How a variant of a body with a shipped controller gets its own: the base's controller, fine-tuned on the
    variant's own experience with the settings of the base's last training stage (and `flip_penalty`, if given,
    as its penalty for a fall). None when the body has no base with a controller, or when the two differ in
    their observations or actions (not a variant)."""
    base = get_morphology(morphology).base
    shipped = shipped_controller(base) if base else None
    if shipped is None:
        return None
    if _maze_shapes(morphology) != _maze_shapes(base):
        return None
    made = json.loads(shipped.with_suffix(".json").read_text()) if shipped.with_suffix(".json").is_file() else {}
    # a stage recorded without `value_hidden` ran before the field existed, its value network as wide as `hidden`
    settings = {"value_hidden": None, **made.get("config", {}), "morphology": morphology, "init_from": str(shipped),
                "seed": seed, "torch_threads": torch_threads,
                **({} if flip_penalty is None else {"flip_penalty": flip_penalty})}
    return ControllerConfig.from_dict(settings, strict=False)  # a field since gone from the record is dropped


GAIN_FACTORS = (1.0, 0.75, 0.5, 0.35)
"""The gains `calibrate_gain` tries, as fractions of the starting controller's own."""


def calibrate_gain(cfg: ControllerConfig, walks: int = 10, max_fall_rate: float = 0.1,
                   factors: tuple[float, ...] = GAIN_FACTORS) -> tuple[float, list[dict[str, float]]]:
    """The action gain a variant's controller starts its fine-tuning at: `cfg.init_from`'s controller walks
    `walks` random paths on `cfg.morphology` at each fraction of its own gain, and the fastest gain that falls
    in at most `max_fall_rate` of the walks wins (else the one that falls least). A body with stronger actuators
    or lighter limbs than the base (heavy_ant's gear x2) flips at the base's gain and walks at a lower one, which
    fine-tuning alone does not find. Returns the gain and each gain's measurement."""
    policy = load_policy_module(cfg.init_from)
    base = float(policy.kwargs.get("action_gain", 1.0))
    measured = []
    for factor in factors:
        walked = path_following(policy.with_gain(base * factor), cfg, episodes=walks)
        measured.append({"gain": base * factor, "fall_rate": walked["fall_rate"],
                         "cells_per_100_steps": 100 * walked["cells_per_step"]})
    safe = [m for m in measured if m["fall_rate"] <= max_fall_rate]
    best = max(safe, key=lambda m: m["cells_per_100_steps"]) if safe else \
        min(measured, key=lambda m: (m["fall_rate"], -m["cells_per_100_steps"]))
    return best["gain"], measured


def _maze_shapes(morphology: str) -> tuple[tuple[int, ...], tuple[int, ...]]:
    env = make_maze_env(morphology, "umaze")
    shapes = env.observation_space["observation"].shape, env.action_space.shape
    env.close()
    return shapes


def evaluation(policy: GaussianMLPPolicy, cfg: ControllerConfig) -> dict[str, float]:
    """The task's own measure: `path_following` (a third of `eval_episodes` long walks) or `reach_accuracy`."""
    if cfg.task == "path":
        return path_following(policy, cfg, max(1, cfg.eval_episodes // 3))
    return reach_accuracy(policy, cfg, cfg.eval_episodes)


def _warm_start(ac: ActorCritic, path: str | Path) -> None:
    """Weights of an earlier controller: the whole actor-critic from a run checkpoint, else only the policy (its
    action gain is set by `_setup`, from `_action_gain`)."""
    state = torch.load(path, map_location="cpu", weights_only=False)
    if isinstance(state, dict) and "actor_critic" in state:
        saved, own = state["actor_critic"], ac.state_dict()
        if saved.keys() == own.keys() and all(saved[k].shape == v.shape for k, v in own.items()):
            ac.load_state_dict(saved)
            return
        warnings.warn(f"{path}: its value network's widths differ from this run's `value_hidden`; only its policy "
                      "is loaded, the value network starts fresh", stacklevel=2)
    ac.policy.load_state_dict(load_policy_module(path).state_dict())


def _action_gain(path: str | Path) -> float:
    """The action gain of the controller in `path` (a shipped policy file or a run checkpoint), which the
    fine-tuned one keeps acting at."""
    return float(load_policy_module(path).kwargs.get("action_gain", 1.0))


def ship(policy: GaussianMLPPolicy, cfg: ControllerConfig, folder: str | Path, info: dict[str, Any]) -> Path:
    """Write the controller beside its morphology: controller.pt and controller.json (how it was made, what was
    measured). Measurements already shipped of the same checkpoint are kept (reach accuracy, then path following)."""
    folder = Path(folder)
    path = save_policy(policy, folder / "controller.pt", config=cfg.to_dict())
    record = folder / "controller.json"
    shipped = json.loads(record.read_text()) if record.is_file() else {}
    kept = {k: v for k, v in shipped.items() if k in ("reach_accuracy", "path_following")
            and shipped.get("source") == info.get("source") and shipped.get("action_gain") == info.get("action_gain")}
    record.write_text(json.dumps({"config": cfg.to_dict(), **kept, **info}, indent=2) + "\n")
    return path

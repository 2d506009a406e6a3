"""Evaluation: success rate with a 95% Wilson interval, goal-cell rate, returns, steps to goal, and a picture of
the trajectories over the maze map. `evaluate_policy` serves both `xmorph evaluate` and training-time evaluation.
"""

from __future__ import annotations

import math
import os
import queue
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from xmorph.demos import Trajectory, rollout
from xmorph.maze import Maze


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval for a binomial proportion (95% by default); sound at 0 and n successes."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass
class EvalResult:
    episodes: int
    successes: int
    success_rate: float
    success_ci95: tuple[float, float]
    goal_cell_rate: float
    mean_return: float
    std_return: float
    mean_steps_to_goal: float | None
    """Mean steps until first within 0.45 m of the goal, over the successful episodes (None if none)."""
    mean_length: float
    flip_rate: float
    timeout_rate: float
    """Share of the episodes that ran out of the time limit without reaching the goal: with `flip_rate`, what
    the failures were (the rest ended otherwise, e.g. the body fell out of its healthy range)."""
    seed: int
    trajectories: list[Trajectory] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("trajectories")
        d["success_ci95"] = list(self.success_ci95)
        return d

    def summary(self) -> str:
        lo, hi = self.success_ci95
        steps = "n/a" if self.mean_steps_to_goal is None else f"{self.mean_steps_to_goal:.1f}"
        return (f"success {self.success_rate:.3f} (95% CI {lo:.3f}-{hi:.3f}, {self.successes}/{self.episodes})  "
                f"goal cell {self.goal_cell_rate:.3f}  return {self.mean_return:.3f} +- {self.std_return:.3f}  "
                f"steps to goal {steps}  flipped {self.flip_rate:.3f}  out of time {self.timeout_rate:.3f}")


def evaluate_policy(policy: Callable[[dict[str, np.ndarray]], np.ndarray], env: gym.Env | Sequence[gym.Env],
                    episodes: int = 100, seed: int = 10_000, progress: bool = True,
                    keep_trajectories: bool = True) -> EvalResult:
    """Run `episodes` episodes seeded ``seed, seed+1, ...`` and summarise them.

    Evaluation seeds default to 10 000 and up so that they do not coincide with demonstration seeds (0 and up).
    `policy` is ``policy(obs) -> action``, or a model (`xmorph.SAIL`, ...) whose deployed policy is run. Given
    several copies of the env, episodes run in parallel threads, one env each (MuJoCo releases the GIL while it
    simulates); an episode depends only on its seed, so the result is the same as with one env.
    """
    if hasattr(policy, "actor"):  # a model: act on frozen weights
        policy = policy.actor()
    envs = list(env) if isinstance(env, Sequence) else [env]
    trajectories: list[Trajectory] = []
    returns, lengths, to_goal, cell, flips, timeouts = [], [], [], [], [], []
    trajectories_seen: list[Trajectory] = []  # up to 20, for the time-limit check
    for traj in tqdm(_episodes(policy, envs, episodes, seed), total=episodes, desc="evaluate", unit="ep",
                     disable=not progress, leave=False):
        if len(trajectories_seen) < 20:
            trajectories_seen.append(traj)
        returns.append(float(traj.rewards.sum()))
        lengths.append(len(traj))
        cell.append(bool(traj.goal_cell_reached.any()))
        flips.append(traj.flipped)
        timeouts.append(traj.truncated and not traj.succeeded and not traj.flipped)
        if traj.succeeded:
            to_goal.append(int(np.argmax(traj.success)))
        if keep_trajectories:
            trajectories.append(traj)
    successes = len(to_goal)
    if successes == 0 and trajectories_seen:
        warn_if_time_limit_too_short(envs[0], trajectories_seen)
    return EvalResult(
        episodes=episodes,
        successes=successes,
        success_rate=successes / max(episodes, 1),
        success_ci95=wilson_interval(successes, episodes),
        goal_cell_rate=float(np.mean(cell)) if cell else 0.0,
        mean_return=float(np.mean(returns)) if returns else 0.0,
        std_return=float(np.std(returns)) if returns else 0.0,
        mean_steps_to_goal=float(np.mean(to_goal)) if to_goal else None,
        mean_length=float(np.mean(lengths)) if lengths else 0.0,
        flip_rate=float(np.mean(flips)) if flips else 0.0,
        timeout_rate=float(np.mean(timeouts)) if timeouts else 0.0,
        seed=seed,
        trajectories=trajectories,
    )


def _episodes(policy: Callable, envs: list[gym.Env], episodes: int, seed: int):
    """The episodes seeded ``seed + k`` in order, run on whichever of `envs` is free."""
    if len(envs) == 1:
        yield from (rollout(envs[0], policy, seed=seed + k) for k in range(episodes))
        return
    free: queue.Queue = queue.Queue()
    for env in envs:
        free.put(env)

    def episode(k: int) -> Trajectory:
        env = free.get()
        try:
            return rollout(env, policy, seed=seed + k)
        finally:
            free.put(env)

    with ThreadPoolExecutor(len(envs)) as pool:
        yield from pool.map(episode, range(episodes))


_WARNED_TIME_LIMITS: set[tuple[str, int]] = set()


def warn_if_time_limit_too_short(env: gym.Env, trajectories: list[Trajectory]) -> bool:
    """Warn (once per env id and limit) when these maze episodes, none of which reached the goal, all ran out
    of the time limit, most of them a third of the way to the goal or more: the body is likely too slow for the
    maze's time limit, and training would score every episode a failure."""
    limit = getattr(env.spec, "max_episode_steps", None)
    maze = getattr(env.unwrapped, "maze_spec", None)
    if (limit is None or maze is None or (env.spec.id, limit) in _WARNED_TIME_LIMITS
            or any(t.succeeded or t.flipped or not t.truncated for t in trajectories)):
        return False

    def cells_left(t: Trajectory, k: int) -> int:  # along the maze's corridors, not through its walls
        return len(maze.shortest_path(maze.cell_of(t.positions[k]), maze.cell_of(t.desired_goals[k] / t.cell_size)))

    start = np.array([cells_left(t, 0) for t in trajectories])
    end = np.array([cells_left(t, -1) for t in trajectories])
    if np.mean((end > 0) & (start - end >= (start - 1) / 3)) < 0.5:  # most got a third of the way or more
        return False
    _WARNED_TIME_LIMITS.add((env.spec.id, limit))
    warnings.warn(f"{env.spec.id}: no episode reached the goal and every one ran out of its {limit} steps, most "
                  f"of them a third of the way or more ({float(np.mean(end)):.1f} of {float(np.mean(start)):.1f} "
                  f"cells of the path left on average): the time limit may be too short for this body. A maze's "
                  f"YAML sets it per body (max_episode_steps: {{body: steps}}).", stacklevel=3)
    return True


def plot_trajectories(maze: Maze, trajectories: list[Trajectory], path: str | os.PathLike,
                      title: str = "", success_radius: float = 0.45) -> Path:
    """Draw goal-space trajectories over the maze map (walls grey; green successes, red failures, purple
    flips, each flip's end marked x), the starts (blue) and the goal region, `success_radius` metres (the
    env's `success_radius`) around the first episode's goal, with a legend that counts each kind."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Rectangle

    rows, cols = maze.shape
    fig, ax = plt.subplots(figsize=(max(3.0, cols * 0.7) + 1.8, max(3.0, rows * 0.7)), dpi=120)  # + the legend
    for i in range(rows):
        for j in range(cols):
            if maze.map[i][j] == 1:
                x, y = maze.cell_center((i, j))
                ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, color="0.55", lw=0))
    kinds = {"reached the goal": "tab:green", "did not": "tab:red", "flipped": "tab:purple"}
    counts = dict.fromkeys(kinds, 0)
    for traj in trajectories:
        kind = "reached the goal" if traj.succeeded else "flipped" if traj.flipped else "did not"
        counts[kind] += 1
        ax.plot(traj.positions[:, 0], traj.positions[:, 1], color=kinds[kind], alpha=0.35, lw=1)
        ax.plot(*traj.positions[0], "o", color="tab:blue", ms=2.5, alpha=0.6)
        if kind == "flipped":
            ax.plot(*traj.positions[-1], "x", color=kinds[kind], ms=4)
    for traj in trajectories[:1]:  # the goal region of the first episode (goals vary by the position noise)
        ax.add_patch(Circle(traj.desired_goals[0] / traj.cell_size, success_radius / traj.cell_size, color="gold",
                            alpha=0.6))
    ax.set_xlim(-cols / 2, cols / 2)
    ax.set_ylim(-rows / 2, rows / 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    handles = [Line2D([], [], color=c, lw=1.5, label=f"{kind} ({counts[kind]})") for kind, c in kinds.items()
               if counts[kind]]
    handles += [Line2D([], [], marker="o", ls="", color="tab:blue", ms=4, label="start"),
                Line2D([], [], marker="o", ls="", color="gold", ms=8, label="goal region")]
    ax.legend(handles=handles, fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title(title or f"{maze.name}: {counts['reached the goal']}/{len(trajectories)} episodes reached "
                 f"the goal", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path

"""Demonstrations: expert rollouts in a maze, stored as Minari datasets (the Farama format, D4RL's successor).

A `Trajectory` keeps what SAIL needs: the body's states, its actions, its goal-space positions (maze-cell units,
comparable across bodies) and success flags. `save_minari` writes trajectories as a local Minari dataset with
`minari.create_dataset_from_buffers` (offline, no jax); `load_demos` reads such a dataset, ours or one a user
already has (for example D4RL's ``D4RL/pointmaze/umaze-v2``), and checks that it fits the expert's body.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from xmorph.errors import XmorphError
from xmorph.goals import flatten_goal_obs
from xmorph.maze_env import SUCCESS_RADIUS, MazeEnv
from xmorph.morphology import get_morphology
from xmorph.registration import env_id, make_task_env


@dataclass
class Trajectory:
    """One episode. Arrays over time: T actions and T+1 observations (the last is the final state).

    A maze episode has goals and goal-space positions; an episode of a standard Gymnasium task (flat
    observations, e.g. Ant-v5) has None there and its observations are its states."""

    observations: np.ndarray    # (T+1, obs_dim) the body's policy observation
    achieved_goals: np.ndarray | None  # (T+1, 2) x, y in metres
    desired_goals: np.ndarray | None   # (T+1, 2) goal in metres
    positions: np.ndarray | None       # (T+1, 2) x, y in the goal space (maze-cell units)
    actions: np.ndarray         # (T, act_dim)
    rewards: np.ndarray         # (T,)
    success: np.ndarray         # (T+1,) bool, within 0.45 m of the goal (all False without a goal)
    goal_cell_reached: np.ndarray | None = None  # (T+1,) bool, inside the goal's maze cell
    terminated: bool = False
    truncated: bool = False
    flipped: bool = False
    cell_size: float = 1.0
    """Metres per maze cell for this body: positions = achieved_goals / cell_size."""
    goal_in_observation: bool = True
    """Whether `observations` already contain x, y (point) or not (ant); decides what `states` is."""
    state_dims: int | None = None
    """A flat episode's state is its observations' first `state_dims` entries (None: all; see
    `Morphology.task_state_dims`)."""

    def __len__(self) -> int:
        return len(self.actions)

    @property
    def states(self) -> np.ndarray:
        """The body's full state over time: x, y (metres) followed by the rest of the observation; in a
        standard Gymnasium task, the observation's first `state_dims` entries."""
        if self.desired_goals is None:
            return self.observations[:, :self.state_dims]
        return body_states(self.observations, self.achieved_goals, self.goal_in_observation)

    def policy_inputs(self) -> np.ndarray:
        """What a maze policy sees at each step (see `xmorph.rl.policy.flatten_goal_obs`)."""

        if self.desired_goals is None:
            return self.observations
        return flatten_goal_obs({"observation": self.observations, "achieved_goal": self.achieved_goals,
                                 "desired_goal": self.desired_goals}, self.cell_size)

    @property
    def succeeded(self) -> bool:
        return bool(self.success.any())


def body_states(observation: np.ndarray, achieved_goal: np.ndarray, goal_in_observation: bool) -> np.ndarray:
    """x, y (metres) then the rest of the body's observation, for one observation or a batch."""
    return observation if goal_in_observation else np.concatenate([achieved_goal, observation], axis=-1)


# --------------------------------------------------------------------------------------------------------------
# Rollouts
# --------------------------------------------------------------------------------------------------------------


def rollout(env: gym.Env, policy: Callable[[Any], np.ndarray], seed: int | None = None,
            options: dict[str, Any] | None = None) -> Trajectory:
    """Run one episode of `policy` in a (wrapped) MazeEnv, or in a task with flat observations, and record it."""
    obs, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    observations, infos = [obs], [info]
    actions, rewards = [], []
    terminated = truncated = False
    while not (terminated or truncated):
        action = np.asarray(policy(obs), dtype=np.float64)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        rewards.append(reward)
        observations.append(obs)
        infos.append(info)
    actions = np.array(actions).reshape(len(actions), -1)
    rewards = np.array(rewards, dtype=np.float64)
    if not isinstance(obs, dict):  # a standard task: its observations are its states
        return Trajectory(observations=np.array(observations, dtype=np.float64), achieved_goals=None,
                          desired_goals=None, positions=None, actions=actions, rewards=rewards,
                          success=np.zeros(len(observations), bool), terminated=bool(terminated),
                          truncated=bool(truncated))
    maze_env = env.unwrapped
    achieved = np.array([o["achieved_goal"] for o in observations])
    return Trajectory(
        observations=np.array([o["observation"] for o in observations]),
        achieved_goals=achieved,
        desired_goals=np.array([o["desired_goal"] for o in observations]),
        positions=maze_env.to_goal_space(achieved),
        actions=actions,
        rewards=rewards,
        success=np.array([i["success"] for i in infos], dtype=bool),
        goal_cell_reached=np.array([i.get("goal_cell_reached", False) for i in infos], dtype=bool),
        terminated=bool(terminated),
        truncated=bool(truncated),
        flipped=bool(info.get("flipped", False)),
        goal_in_observation=maze_env.morphology.goal_in_observation,
        cell_size=maze_env.cell_size,
    )


def collect_demonstrations(env: gym.Env, policy: Callable, n: int, seed: int = 0, only_successful: bool = True,
                           max_attempts: int | None = None, progress: bool = True) -> list[Trajectory]:
    """`n` episodes of `policy`, seeded ``seed, seed+1, ...``; failures are skipped when `only_successful`."""
    max_attempts = max_attempts or 10 * n
    demos: list[Trajectory] = []
    attempt = 0
    with tqdm(total=n, desc="demonstrations", unit="ep", disable=not progress, leave=False) as bar:
        while len(demos) < n:
            if attempt >= max_attempts:
                raise XmorphError(f"the expert succeeded in only {len(demos)} of {attempt} episodes; "
                                  f"wanted {n} successful demonstrations")
            traj = rollout(env, policy, seed=seed + attempt)
            attempt += 1
            if traj.succeeded or not only_successful:
                demos.append(traj)
                bar.update(1)
    return demos


# --------------------------------------------------------------------------------------------------------------
# Minari datasets
# --------------------------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _minari_root(root: str | os.PathLike | None) -> Iterator[None]:
    """Point Minari at `root` for the duration (Minari reads MINARI_DATASETS_PATH at every call)."""
    if root is None:
        yield
        return
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(root).resolve())
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def save_minari(trajectories: list[Trajectory], dataset_id: str, env: gym.Env, root: str | os.PathLike,
                description: str = "", algorithm_name: str = "xmorph") -> Path:
    """Write trajectories as the Minari dataset `dataset_id` under folder `root`; returns the dataset folder."""
    import minari
    from minari.data_collector import EpisodeBuffer

    buffers = []
    for k, t in enumerate(trajectories):
        if t.achieved_goals is None:  # a flat-observation task
            buffers.append(EpisodeBuffer(
                id=k, observations=t.observations, actions=t.actions, rewards=list(t.rewards),
                terminations=[False] * (len(t) - 1) + [t.terminated],
                truncations=[False] * (len(t) - 1) + [t.truncated]))
            continue
        buffers.append(EpisodeBuffer(
            id=k,
            observations={"observation": t.observations, "achieved_goal": t.achieved_goals,
                          "desired_goal": t.desired_goals},
            actions=t.actions,
            rewards=list(t.rewards),
            terminations=[False] * (len(t) - 1) + [t.terminated],
            truncations=[False] * (len(t) - 1) + [t.truncated],
            infos={"success": t.success, "position": t.positions,
                   "goal_cell_reached": (t.goal_cell_reached if t.goal_cell_reached is not None
                                         else np.zeros(len(t) + 1, dtype=bool))},
        ))
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    with _minari_root(root), warnings.catch_warnings():
        # Minari nags about author e-mail and code permalinks; a local dataset has neither.
        warnings.filterwarnings("ignore", category=UserWarning, module="minari")
        if (root / dataset_id).exists():
            raise XmorphError(f"dataset {dataset_id!r} already exists in {root}; choose another --out or id")
        minari.create_dataset_from_buffers(
            dataset_id=dataset_id, buffer=buffers, env=env.spec, eval_env=env.spec,
            algorithm_name=algorithm_name, author="xmorph",
            description=description or "xmorph demonstrations", data_format="hdf5",
            action_space=env.action_space, observation_space=env.observation_space,
        )
    return root / dataset_id


def find_dataset(path_or_id: str | os.PathLike) -> Path:
    """The folder of a Minari dataset given its folder, a folder holding exactly one dataset, or its id in
    Minari's dataset root ($MINARI_DATASETS_PATH or ~/.minari/datasets)."""
    p = Path(path_or_id)
    if (p / "data" / "metadata.json").is_file():
        return p
    if p.is_dir():
        found = sorted({m.parent.parent for m in p.rglob("data/metadata.json")})
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            raise XmorphError(f"{p} holds {len(found)} Minari datasets ({', '.join(str(f.relative_to(p)) for f in found)}); "
                              "name one")
    from minari.storage.datasets_root_dir import get_dataset_path

    candidate = get_dataset_path(str(path_or_id))
    if (candidate / "data" / "metadata.json").is_file():
        return candidate
    raise XmorphError(f"no Minari dataset at {path_or_id!s} (a dataset folder, a folder with one dataset, or an "
                      f"id under {get_dataset_path()})")


def load_demos(path_or_id: str | os.PathLike, expert: str = "point", cell_size: float | None = None,
               min_length: int = 2, flat: bool = False, maze: str | None = None) -> list[Trajectory]:
    """Read a Minari dataset of goal-conditioned maze episodes as trajectories of the `expert` morphology, or
    with `flat`, episodes of the expert's standard Gymnasium task (flat observations, e.g. D4RL's MuJoCo sets).

    Checked once, here: a maze dataset's observation must be a goal dict (as PointMaze/AntMaze and ours); the
    dimensions must match what the expert body observes and does; with `maze`, a dataset recorded in an xmorph
    maze must have been recorded in that one; every value must be finite. The error names the file, and the
    first offending episode and field.
    """
    import minari

    folder = find_dataset(path_or_id)
    dataset = minari.MinariDataset(folder / "data")
    recorded = dataset.spec.env_spec.id if dataset.spec.env_spec is not None else None
    if maze is not None and recorded and recorded.startswith("xmorph/") and recorded != env_id(expert, maze):
        raise XmorphError(f"dataset {folder} was recorded in {recorded}, not in {env_id(expert, maze)} (maze "
                          f"{maze!r}): record demonstrations in that maze (xmorph demos --maze {maze})")
    if flat:
        return _checked(_load_flat_demos(dataset, folder, expert, min_length), folder)
    morph = get_morphology(expert)

    probe = MazeEnv(morph.name, "umaze")
    obs_dim = probe.observation_space["observation"].shape[0]
    act_dim = probe.action_space.shape[0]
    cell = cell_size or morph.maze_cell_size
    probe.close()

    space = dataset.observation_space
    if not isinstance(space, gym.spaces.Dict) or not {"observation", "achieved_goal"} <= set(space.spaces):
        raise XmorphError(f"dataset {folder}: observations are {type(space).__name__}, not a goal dict with "
                          "'observation' and 'achieved_goal' (as PointMaze/AntMaze datasets)")
    got_obs = space["observation"].shape[0]
    got_act = dataset.action_space.shape[0]
    if got_obs != obs_dim or got_act != act_dim:
        raise XmorphError(f"dataset {folder}: observation has {got_obs} dims and action {got_act}, but expert "
                          f"{expert!r} observes {obs_dim} and acts with {act_dim}")
    trajectories = []
    for ep in dataset.iterate_episodes():
        o = ep.observations
        if len(ep.actions) < min_length - 1:
            continue
        achieved = np.asarray(o["achieved_goal"], dtype=np.float64)
        desired = np.asarray(o.get("desired_goal", achieved), dtype=np.float64)
        infos = ep.infos or {}
        if "success" in infos:
            success = np.asarray(infos["success"], dtype=bool)
        else:
            success = np.linalg.norm(achieved - desired, axis=-1) <= SUCCESS_RADIUS
        trajectories.append(Trajectory(
            observations=np.asarray(o["observation"], dtype=np.float64),
            achieved_goals=achieved,
            desired_goals=desired,
            positions=achieved / cell,
            actions=np.asarray(ep.actions, dtype=np.float64).reshape(len(ep.actions), -1),
            rewards=np.asarray(ep.rewards, dtype=np.float64),
            success=success,
            goal_cell_reached=(np.asarray(infos["goal_cell_reached"], dtype=bool)
                               if "goal_cell_reached" in infos else None),
            terminated=bool(ep.terminations[-1]),
            truncated=bool(ep.truncations[-1]),
            goal_in_observation=morph.goal_in_observation,
            cell_size=cell,
        ))
    return _checked(trajectories, folder)


def _checked(trajectories: list[Trajectory], folder: Path) -> list[Trajectory]:
    """The trajectories, if there is one and all their values are finite."""
    if not trajectories:
        raise XmorphError(f"dataset {folder} has no episodes (long enough to learn from)")
    for k, traj in enumerate(trajectories):
        for name in ("observations", "achieved_goals", "desired_goals", "actions", "rewards"):
            values = getattr(traj, name)
            if values is not None and not np.isfinite(values).all():
                step = int(np.argwhere(~np.isfinite(values))[0][0])
                raise XmorphError(f"dataset {folder}: episode {k}, {name} at step {step} is not finite")
    return trajectories


def _load_flat_demos(dataset, folder: Path, expert: str, min_length: int) -> list[Trajectory]:
    probe = make_task_env(expert)
    obs_dim, act_dim = probe.observation_space.shape[0], probe.action_space.shape[0]
    probe.close()
    space = dataset.observation_space
    if not isinstance(space, gym.spaces.Box):
        raise XmorphError(f"dataset {folder}: observations are {type(space).__name__}, not flat (Box) as a "
                          "standard Gymnasium task's")
    if space.shape[0] != obs_dim or dataset.action_space.shape[0] != act_dim:
        raise XmorphError(f"dataset {folder}: observation has {space.shape[0]} dims and action "
                          f"{dataset.action_space.shape[0]}, but expert {expert!r} observes {obs_dim} and acts "
                          f"with {act_dim} in its standard task")
    state_dims = get_morphology(expert).state_dims(obs_dim)
    trajectories = []
    for ep in dataset.iterate_episodes():
        if len(ep.actions) < min_length - 1:
            continue
        observations = np.asarray(ep.observations, dtype=np.float64)
        trajectories.append(Trajectory(
            observations=observations, achieved_goals=None, desired_goals=None, positions=None,
            actions=np.asarray(ep.actions, dtype=np.float64).reshape(len(ep.actions), -1),
            rewards=np.asarray(ep.rewards, dtype=np.float64), success=np.zeros(len(observations), bool),
            terminated=bool(ep.terminations[-1]), truncated=bool(ep.truncations[-1]), state_dims=state_dims))
    return trajectories

"""MazeEnv: any registered morphology in any registered maze, as a goal-conditioned Gymnasium env.

It builds on gymnasium-robotics' maze machinery (`Maze.make_maze` for the walls, `maze_v4.MazeEnv` for start and
goal sampling, position noise and the 0.45 m success rule), so point and ant behave here as in PointMaze and
AntMaze: the same walls, the same time limits, the same `info["success"]`. What it adds:

- any body: the body comes from the morphology registry, modifiers applied, simulated by the morphology's env;
- episodes end on success by default (``continuing_task=False``) and end as failures when the body flips;
- ``info["goal_cell_reached"]`` besides ``info["success"]``;
- the goal space: `to_goal_space` maps metres to maze-cell units shared by all bodies;
- a step that moves a known body by its env's physics and observation alone (`BODY_MOVES`), skipping the reward
  the body env computes for its own task, which the maze ignores: the same transitions, a faster step;
- no temporary files left behind (gymnasium-robotics 1.4.2 leaves one XML per env in the temp folder).
"""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.ant_v5 import AntEnv
from gymnasium.envs.mujoco.humanoid_v5 import HumanoidEnv
from gymnasium.envs.mujoco.swimmer_v5 import SwimmerEnv
from gymnasium_robotics.envs.maze import maze_v4
from gymnasium_robotics.envs.maze.point import PointEnv

from xmorph.bodies import BodyEnv
from xmorph.errors import SpecError, XmorphError
from xmorph.goals import GoalProjection
from xmorph.maze import Maze, get_maze
from xmorph.morphology import Morphology, get_morphology

SUCCESS_RADIUS = 0.45  # metres, as gymnasium-robotics (not scaled with the cell size)


def _simulate(env, action: np.ndarray) -> np.ndarray:
    env.do_simulation(action, env.frame_skip)
    return env._get_obs()


def _simulate_point(env: PointEnv, action: np.ndarray) -> np.ndarray:
    action = np.clip(action, -1.0, 1.0)
    env._clip_velocity()
    env.do_simulation(action, env.frame_skip)
    return env._get_obs()[0]


# The body envs whose `step` the maze knows, and what of it the maze needs: the physics and the observation,
# not the reward, termination and info that the body env also computes for its own task and the maze
# ignores. Another body env (or one whose `step` is overridden) is stepped whole.
BODY_MOVES = {AntEnv.step: _simulate, HumanoidEnv.step: _simulate, SwimmerEnv.step: _simulate,
              PointEnv.step: _simulate_point, BodyEnv.step: BodyEnv.move}


def _whole_step(env, action: np.ndarray) -> np.ndarray:
    return env.step(action)[0]


class MazeEnv(maze_v4.MazeEnv):
    """A morphology in a maze. Observations are dicts: ``observation``, ``achieved_goal``, ``desired_goal``
    (goals in metres, as gymnasium-robotics); `to_goal_space` converts them to cell units."""

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 50}

    def __init__(
        self,
        morphology: str | Morphology = "point",
        maze: str | Maze = "umaze",
        reward_type: str = "sparse",
        continuing_task: bool = False,
        reset_target: bool = False,
        position_noise_range: float = 0.25,
        render_mode: str | None = None,
        cell_size: float | None = None,
        success_radius: float = SUCCESS_RADIUS,
        **body_kwargs: Any,
    ):
        self.success_radius = success_radius
        self.morphology = get_morphology(morphology)
        self.maze_spec = get_maze(maze)
        scaling = float(cell_size or self.maze_spec.cell_size_for(self.morphology))
        with tempfile.TemporaryDirectory(prefix=f"xmorph-{self.morphology.name}-") as tmp:
            body_xml = self.morphology.write_xml(tmp, "body.xml")
            super().__init__(
                agent_xml_path=str(body_xml),
                reward_type=reward_type,
                continuing_task=continuing_task,
                reset_target=reset_target,
                maze_map=self.maze_spec.gym_map(),
                maze_size_scaling=scaling,
                maze_height=self.morphology.maze_wall_height,
                position_noise_range=position_noise_range,
            )
            # make_maze wrote the maze XML beside the temp folder and never removes it: move it next to the
            # body's assets (so relative asset paths resolve), load it, and let the folder go.
            leaked = Path(self.tmp_xml_file_path)
            maze_xml = Path(tmp) / "maze.xml"
            try:
                shutil.move(str(leaked), maze_xml)
                self.body_env = self.morphology.make_body_env(str(maze_xml), render_mode=render_mode,
                                                              **body_kwargs)
            finally:
                leaked.unlink(missing_ok=True)
        self.tmp_xml_file_path = None

        self._move_body = BODY_MOVES.get(type(self.body_env).step, _whole_step)
        model = self.body_env.model
        self.target_site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "target")
        self._goal_index = list(self.morphology.goal_index)
        self._placement_index = self._root_qpos_index(model)
        _check_moves_in_the_plane(self.morphology, model, self._placement_index)
        self._upside_down = self.morphology.upside_down_test(model, self.body_env.data)
        body_dim = self.body_env.observation_space.shape[0]
        keep = np.ones(body_dim, dtype=bool)
        if not self.morphology.goal_in_observation:
            keep[self._goal_index] = False
        self._keep = np.flatnonzero(keep)

        self.goal_projection = GoalProjection(index=(0, 1), cell_size=scaling)
        self.action_space = self.body_env.action_space
        self.observation_space = spaces.Dict(
            observation=spaces.Box(-np.inf, np.inf, shape=(len(self._keep),), dtype=np.float64),
            achieved_goal=spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64),
            desired_goal=spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64),
        )
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.body_env.dt))}
        self.goal = np.zeros(2)
        self._goal_cell = self.maze_spec.cell_of(self.to_goal_space(self.goal))

    # ---- gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed, options=options)  # samples self.goal and self.reset_pos (metres, with noise)
        self.body_env.init_qpos[self._placement_index] = self.reset_pos
        body_obs, _ = self.body_env.reset(seed=seed)
        obs = self._get_obs(body_obs)
        return obs, self._info(obs["achieved_goal"])

    def step(self, action: np.ndarray):
        obs = self._get_obs(self._move_body(self.body_env, action))
        distance = self._distance_to_goal(obs["achieved_goal"])
        info = self._info(obs["achieved_goal"], distance)
        # `compute_reward`'s numbers from the distance computed once: gymnasium-robotics' reward, whose sparse
        # form counts 0.45 m whatever `success_radius` says
        reward = float(np.exp(-distance)) if self.reward_type == "dense" else float(distance <= SUCCESS_RADIUS)
        terminated = info["flipped"] or (info["success"] and not self.continuing_task)
        self.update_goal(obs["achieved_goal"])
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(terminated), False, info

    def render(self):
        return self.body_env.render()

    def close(self):
        self.body_env.close()

    # ---- goal space ---------------------------------------------------------------------------------------
    def to_goal_space(self, xy_metres: np.ndarray) -> np.ndarray:
        """Metres in this env to maze-cell units (the goal space shared by all bodies)."""
        return self.goal_projection.from_metres(xy_metres)

    @property
    def cell_size(self) -> float:
        return self.goal_projection.cell_size

    @property
    def goal_cell(self) -> tuple[int, int]:
        return self._goal_cell

    @property
    def dt(self) -> float:
        return self.body_env.dt

    @property
    def model(self) -> mujoco.MjModel:
        return self.body_env.model

    @property
    def data(self) -> mujoco.MjData:
        return self.body_env.data

    # ---- internals ----------------------------------------------------------------------------------------
    def update_target_site_pos(self) -> None:
        # gymnasium-robotics calls this whenever the goal moves (reset, a continuing task's new goal): the
        # one place to refresh what depends on the goal, instead of recomputing it on every step.
        self._goal_cell = self.maze_spec.cell_of(self.to_goal_space(self.goal))
        height = self.maze.maze_height / 2 * self.maze.maze_size_scaling
        self.body_env.model.site_pos[self.target_site_id] = np.append(self.goal, height)

    def _get_obs(self, body_obs: np.ndarray) -> dict[str, np.ndarray]:
        body_obs = np.asarray(body_obs, dtype=np.float64)  # indexing copies: the dict owns its arrays
        return {
            "observation": body_obs[self._keep],
            "achieved_goal": body_obs[self._goal_index],
            "desired_goal": np.array(self.goal, dtype=np.float64),
        }

    def _distance_to_goal(self, achieved: np.ndarray) -> float:
        dx, dy = (achieved - self.goal).tolist()  # in Python floats: numpy's per-call cost, not the sum, dominates
        return math.sqrt(dx * dx + dy * dy)

    def _info(self, achieved: np.ndarray, distance: float | None = None) -> dict[str, Any]:
        if distance is None:
            distance = self._distance_to_goal(achieved)
        x, y = achieved.tolist()
        cell = self.maze_spec.cell_of((x / self.cell_size, y / self.cell_size))
        return {"success": distance <= self.success_radius, "goal_cell_reached": cell == self._goal_cell,
                "flipped": self._flipped()}

    def _flipped(self) -> bool:
        return self._upside_down is not None and self._upside_down()

    def _root_qpos_index(self, model: mujoco.MjModel) -> list[int]:
        if self.morphology.root_joint:
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.morphology.root_joint)
            if jid < 0:
                raise SpecError(self.morphology.source, "root_joint",
                                f"no joint named {self.morphology.root_joint!r} in the body")
            adr = int(model.jnt_qposadr[jid])
            return [adr, adr + 1]
        return list(self.morphology.goal_index)


def _check_moves_in_the_plane(morphology: Morphology, model: mujoco.MjModel, qpos_index: list[int]) -> None:
    """A body walks a maze only if the qpos entries that place it are motions along x and y: a free joint's
    first two, or slide joints along x and y. A planar walker (Hopper's root slides along x and z) cannot, and
    is refused here rather than trained on a y that is its height."""
    for k, (axis, name) in zip(qpos_index, ((0, "x"), (1, "y"))):
        joint = max((j for j in range(model.njnt) if model.jnt_qposadr[j] <= k), key=lambda j: model.jnt_qposadr[j])
        kind, offset = model.jnt_type[joint], k - int(model.jnt_qposadr[joint])
        free = kind == mujoco.mjtJoint.mjJNT_FREE and offset == axis
        slide = kind == mujoco.mjtJoint.mjJNT_SLIDE and abs(float(model.jnt_axis[joint][axis])) > 0.99
        if not (free or slide):
            joint_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint) or f"joint {joint}"
            raise XmorphError(f"{morphology.name!r} cannot walk a maze: qpos[{k}], which would be its {name}, belongs "
                              f"to {joint_name!r}, not a motion along {name}; a maze needs a free root joint or slide "
                              "joints along x and y (`root_joint` names the free one, `goal.index` the entries)")


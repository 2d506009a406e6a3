"""A generic Gymnasium MuJoCo env for a user's own body: observation = (qpos, qvel), action = actuator controls.

A joint that turns without end (a wheel) can be left out of the observed qpos (`unobserved_joints`): its angle
grows with the distance driven and says nothing about the body's state, so a policy would only learn to ignore it.

Bodies that Gymnasium or gymnasium-robotics already simulate (point, ant) use those envs instead, so that their
physics match what PointMaze/AntMaze users know; a new body declared only by an MJCF file runs here.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from xmorph.errors import XmorphError


_ONE_ENTRY_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


class BodyEnv(MujocoEnv):
    """The bare body: no task, no reward, no termination (the maze around it supplies those)."""

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}

    def __init__(self, xml_file: str, frame_skip: int = 1, reset_noise_scale: float = 0.0,
                 unobserved_joints: tuple[str, ...] = (), **kwargs: Any):
        self._reset_noise_scale = reset_noise_scale
        # Observation size is known only after the model is loaded; MujocoEnv needs a space up front.
        placeholder = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
        super().__init__(xml_file, frame_skip, observation_space=placeholder, **kwargs)
        self.metadata = {**self.metadata, "render_fps": int(np.round(1.0 / self.dt))}
        self._observed_qpos = np.delete(np.arange(self.model.nq), self._qpos_entries(unobserved_joints))
        size = len(self._observed_qpos) + self.model.nv
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)

    def _qpos_entries(self, joints) -> list[int]:
        """The qpos entries of the named hinge or slide joints."""
        entries = []
        for name in joints:
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0 or int(self.model.jnt_type[jid]) not in _ONE_ENTRY_JOINTS:
                names = [self.model.joint(j).name for j in range(self.model.njnt)]
                raise XmorphError(f"unobserved_joints: {name!r} is not a hinge or slide joint of the body "
                                  f"(its joints: {', '.join(names)})")
            entries.append(int(self.model.jnt_qposadr[jid]))
        return entries

    def step(self, action: np.ndarray):
        obs = self.move(action)
        if self.render_mode == "human":
            self.render()
        return obs, 0.0, False, False, {}

    def move(self, action: np.ndarray) -> np.ndarray:
        """The physics of a step and the observation after it (what a maze needs of `step`)."""
        self.do_simulation(np.clip(action, self.action_space.low, self.action_space.high), self.frame_skip)
        return self._get_obs()

    def reset_model(self) -> np.ndarray:
        noise = self._reset_noise_scale
        qpos = self.init_qpos + self.np_random.uniform(-noise, noise, size=self.model.nq)
        qvel = self.init_qvel + noise * self.np_random.standard_normal(self.model.nv)
        self.set_state(qpos, qvel)
        return self._get_obs()

    def _get_obs(self) -> np.ndarray:
        return np.concatenate([self.data.qpos[self._observed_qpos], self.data.qvel]).astype(np.float64)

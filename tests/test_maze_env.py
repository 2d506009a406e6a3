import glob
import os
import tempfile

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import xmorph
from xmorph.maze_env import MazeEnv


@pytest.mark.parametrize("maze", ["umaze", "medium", "large"])
@pytest.mark.parametrize("body", ["point", "ant"])
def test_check_env_passes(body, maze):
    env = gym.make(xmorph.env_id(body, maze))
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_registered_ids_and_time_limits_match_gymnasium_robotics():
    assert xmorph.env_id("ant", "umaze") == "xmorph/AntMaze-UMaze-v0"
    for body, maze, steps in [("point", "umaze", 300), ("point", "large", 800), ("ant", "umaze", 700),
                              ("ant", "medium", 1000)]:
        assert gym.spec(xmorph.env_id(body, maze)).max_episode_steps == steps


def test_gym_make_with_module_prefix():
    env = gym.make("xmorph:xmorph/PointMaze-UMaze-v0")
    env.reset(seed=0)
    env.close()


def test_no_temporary_files_left_behind():
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "*")))
    for body in ("point", "ant"):
        for _ in range(3):
            env = MazeEnv(body, "umaze")
            env.reset(seed=0)
            env.close()
    after = set(glob.glob(os.path.join(tempfile.gettempdir(), "*")))
    assert after - before == set()


def test_observations_match_pointmaze_and_antmaze_layout():
    point = MazeEnv("point", "umaze")
    obs, _ = point.reset(seed=0)
    assert obs["observation"].shape == (4,)
    np.testing.assert_allclose(obs["observation"][:2], obs["achieved_goal"])
    ant = MazeEnv("ant", "umaze")
    obs, _ = ant.reset(seed=0)
    assert obs["observation"].shape == (27,) and ant.action_space.shape == (8,)
    assert ant.dt == pytest.approx(0.05) and point.dt == pytest.approx(0.01)


def test_same_physics_as_antmaze():
    """The ant in our U-maze moves exactly as in gymnasium-robotics' AntMaze_UMaze-v5 for the same actions."""
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    theirs = gym.make("AntMaze_UMaze-v5", include_cfrc_ext_in_observation=False, continuing_task=False).unwrapped
    ours = MazeEnv("ant", "umaze")
    cell = {"reset_cell": np.array([1, 1]), "goal_cell": np.array([3, 1])}
    o_t, _ = theirs.reset(seed=3, options=cell)
    o_o, _ = ours.reset(seed=3, options=cell)
    np.testing.assert_allclose(o_o["achieved_goal"], o_t["achieved_goal"])
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(-0.3, 0.3, 8)
        o_t, *_ = theirs.step(a)
        o_o, *_ = ours.step(a)
    np.testing.assert_allclose(o_o["achieved_goal"], o_t["achieved_goal"], atol=1e-9)
    np.testing.assert_allclose(o_o["observation"], o_t["observation"], atol=1e-9)
    theirs.close()
    ours.close()


def _steps(env, seed, actions):
    """`actions` from a reset seeded `seed`, resetting whenever an episode ends: every step's outcome."""
    env.reset(seed=seed)
    out = []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            env.reset()
    return out


@pytest.mark.parametrize("body, steps", [("ant", 760), ("point", 420), ("rover", 760)])
def test_a_maze_moves_a_known_body_as_its_own_env_step_would(body, steps):
    """The maze steps a body whose env it knows by that env's physics and observation alone (`BODY_MOVES`):
    every transition, through episode ends and resets, is bit for bit the one stepping the body env whole."""
    from xmorph import maze_env

    rng = np.random.default_rng(0)
    env = xmorph.make_maze_env(body, "umaze")
    actions = rng.uniform(-1, 1, (steps, env.action_space.shape[0]))
    assert env.unwrapped._move_body is not maze_env._whole_step
    lean = _steps(env, 11, actions)
    env.unwrapped._move_body = maze_env._whole_step
    whole = _steps(env, 11, actions)
    assert any(terminated or truncated for _, _, terminated, truncated, _ in whole)  # through a reset
    for (obs, *rest), (obs_w, *rest_w) in zip(lean, whole, strict=True):
        for key in obs_w:
            np.testing.assert_array_equal(obs[key], obs_w[key])
        assert rest == rest_w
    env.close()


def test_same_cell_same_goal_space_coordinates_for_point_and_ant():
    point, ant = MazeEnv("point", "medium"), MazeEnv("ant", "medium")
    maze = point.maze_spec
    for cell in maze.free_cells:
        options = {"reset_cell": np.array(cell), "goal_cell": np.array(maze.goal_cells[0])}
        p, _ = point.reset(seed=0, options=options)
        a, _ = ant.reset(seed=0, options=options)  # same seed: same relative position noise in the cell
        gp, ga = point.to_goal_space(p["achieved_goal"]), ant.to_goal_space(a["achieved_goal"])
        np.testing.assert_allclose(gp, ga, atol=1e-9)
        assert maze.cell_of(gp) == cell
    assert ant.cell_size == 4.0 * point.cell_size


def test_success_terminates_and_goal_cell_is_reported():
    env = MazeEnv("point", "umaze")
    env.reset(seed=0)
    env.body_env.set_state(np.array(env.goal), np.zeros(2))  # qpos = (x, y) at the goal
    obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert info["success"] and terminated and reward == 1.0 and info["goal_cell_reached"]


def test_continuing_task_does_not_terminate_on_success():
    env = MazeEnv("point", "umaze", continuing_task=True)
    env.reset(seed=0)
    env.body_env.set_state(np.array(env.goal), np.zeros(2))
    _, _, terminated, _, info = env.step(np.zeros(2))
    assert info["success"] and not terminated


def test_flipped_ant_ends_the_episode_as_failure():
    env = MazeEnv("ant", "umaze")
    env.reset(seed=0)
    qpos = env.data.qpos.copy()
    qpos[2] = 0.5
    qpos[3:7] = [0.0, 1.0, 0.0, 0.0]  # rotated 180 degrees about x: on its back
    env.body_env.set_state(qpos, np.zeros_like(env.data.qvel))
    _, reward, terminated, _, info = env.step(np.zeros(8))
    assert info["flipped"] and terminated and not info["success"] and reward == 0.0


def test_dense_reward_option():
    env = MazeEnv("point", "umaze", reward_type="dense")
    obs, _ = env.reset(seed=0)
    _, reward, *_ = env.step(np.zeros(2))
    assert 0.0 < reward < 1.0


@pytest.mark.parametrize("reward_type", ["sparse", "dense"])
def test_step_reward_and_success_follow_the_maze_rules(reward_type):
    # the step computes its distance once; its reward must be gymnasium-robotics' `compute_reward` and its
    # success and goal cell the norm's and the maze's, on steps near the goal as well as far from it
    env = MazeEnv("point", "umaze", reward_type=reward_type, continuing_task=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    seen_success = False
    for t in range(300):
        if t % 50 == 0:  # put the point near the goal now and then, within and beyond the success radius
            qpos = env.data.qpos.copy()
            qpos[:2] = env.goal + rng.uniform(-0.6, 0.6, 2)
            env.body_env.set_state(qpos, np.zeros_like(env.data.qvel))
        obs, reward, _, _, info = env.step(rng.uniform(-1.0, 1.0, 2))
        achieved = obs["achieved_goal"]
        assert reward == float(env.compute_reward(achieved, env.goal, info))
        assert info["success"] == (np.linalg.norm(achieved - env.goal) <= env.success_radius)
        assert info["goal_cell_reached"] == (env.maze_spec.cell_of(env.to_goal_space(achieved)) == env.goal_cell)
        seen_success |= info["success"]
    assert seen_success

import numpy as np
import pytest

import xmorph
from xmorph.demos import rollout
from xmorph.experts import make_expert
from xmorph.errors import XmorphError


def _success_rate(maze: str, episodes: int, noise: float) -> float:
    env = xmorph.make_maze_env("point", maze)
    expert = make_expert("point", env, noise=noise, seed=0)
    wins = sum(rollout(env, expert, seed=1000 + k).succeeded for k in range(episodes))
    env.close()
    return wins / episodes


def test_expert_solves_umaze_99_of_100():
    assert _success_rate("umaze", 100, noise=0.1) >= 0.99


@pytest.mark.parametrize("maze", ["medium", "large"])
def test_expert_solves_every_builtin_maze(maze):
    assert _success_rate(maze, 20, noise=0.1) == 1.0


def test_expert_with_heavy_noise_still_reaches_the_goal():
    assert _success_rate("umaze", 20, noise=0.5) >= 0.95


def test_random_policy_rarely_succeeds():
    """The success test above can fail: a random point mass does not cross the U-maze."""
    from xmorph.rl.policy import RandomPolicy

    env = xmorph.make_maze_env("point", "umaze")
    policy = RandomPolicy(env.action_space, seed=0)
    wins = sum(rollout(env, policy, seed=k).succeeded for k in range(20))
    assert wins <= 2


def test_expert_refuses_other_bodies():
    env = xmorph.make_maze_env("ant", "umaze")
    with pytest.raises(XmorphError, match="point mass"):
        make_expert("point", env)
    with pytest.raises(XmorphError, match="unknown expert"):
        make_expert("sac", env)


def test_waypoints_follow_the_grid_path():
    env = xmorph.make_maze_env("point", "umaze")
    expert = make_expert("point", env)
    maze = env.unwrapped.maze_spec
    start, goal = maze.cell_center((1, 1)), maze.cell_center((3, 1))
    np.testing.assert_allclose(expert.waypoint(start, goal), maze.cell_center((1, 2)))
    np.testing.assert_allclose(expert.waypoint(maze.cell_center((3, 2)), goal), goal)

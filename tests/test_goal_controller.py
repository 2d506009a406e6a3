import numpy as np
import pytest

import xmorph
from xmorph.controller import (ControllerConfig, GoalController, PathTask, SubgoalTask, in_line_of_sight,
                               path_following, reach_accuracy)
from xmorph.goals import relative_goal_obs
from xmorph.rl.policy import load_policy_module


def test_subgoals_are_nearby_and_on_free_floor():
    task = SubgoalTask(xmorph.make_maze_env("ant", "arena", continuing_task=True), 0.5, 1.0)
    maze = task.maze_env.maze_spec
    for seed in range(20):
        obs, _ = task.reset(seed=seed)
        d = np.linalg.norm(obs["desired_goal"] - obs["achieved_goal"]) / task.cell
        assert 0.5 - 1e-6 <= d <= 1.0 + 1e-6
        assert maze.is_free(maze.cell_of(obs["desired_goal"] / task.cell))


def test_progress_is_rewarded_and_flips_are_penalised():
    task = SubgoalTask(xmorph.make_maze_env("point", "arena", continuing_task=True), 0.5, 0.5)
    obs, _ = task.reset(seed=0)
    toward = np.clip(10 * (obs["desired_goal"] - obs["achieved_goal"]), -1, 1)
    rewards = [task.step(toward)[1] for _ in range(10)]
    obs, _ = task.reset(seed=0)
    away = -np.clip(10 * (obs["desired_goal"] - obs["achieved_goal"]), -1, 1)
    assert sum(rewards) > 0 > sum(task.step(away)[1] for _ in range(10))
    x = relative_goal_obs(obs, task.cell)
    np.testing.assert_allclose(x[-2:], (obs["desired_goal"] - obs["achieved_goal"]) / task.cell)

    ant = SubgoalTask(xmorph.make_maze_env("ant", "arena", continuing_task=True))
    ant.reset(seed=0)
    qpos = ant.maze_env.data.qpos.copy()
    qpos[2], qpos[3:7] = 0.5, [0, 1, 0, 0]
    ant.maze_env.body_env.set_state(qpos, np.zeros_like(ant.maze_env.data.qvel))
    _, reward, terminated, _, info = ant.step(np.zeros(8))
    assert terminated and info["flipped"] and reward < -1.0


def test_the_tilt_cost_charges_sin_squared_of_the_torsos_tilt_and_nothing_when_level():
    def step_tilted(task, degrees):
        task.reset(seed=0)
        qpos = task.maze_env.data.qpos.copy()
        half = np.radians(degrees) / 2  # about the x axis, so the torso's z axis keeps z = cos(tilt)
        qpos[2], qpos[3:7] = 0.75, [np.cos(half), np.sin(half), 0, 0]
        task.maze_env.body_env.set_state(qpos, np.zeros_like(task.maze_env.data.qvel))
        return task.step(np.zeros(8))

    for make in (lambda cost: SubgoalTask(xmorph.make_maze_env("ant", "arena", continuing_task=True),
                                          tilt_cost=cost),
                 lambda cost: PathTask(xmorph.make_maze_env("ant", "arena", continuing_task=True),
                                       tilt_cost=cost)):
        plain, tilted = make(0.0), make(2.0)
        _, free, _, _, _ = step_tilted(plain, 40)
        _, charged, terminated, _, _ = step_tilted(tilted, 40)
        up = float(tilted.maze_env.data.xmat[tilted.maze_env.model.body("torso").id, 8])
        assert not terminated and 0.5 < up < 0.9
        np.testing.assert_allclose(free - charged, 2.0 * (1 - up * up), rtol=1e-9)
        _, free, _, _, _ = step_tilted(plain, 0)
        _, charged, _, _, _ = step_tilted(tilted, 0)
        assert abs(free - charged) < 1e-3

    point = xmorph.make_maze_env("point", "arena", continuing_task=True)
    with pytest.raises(xmorph.XmorphError, match="upright part"):
        PathTask(point, tilt_cost=1.0)


def test_controller_training_runs_resumes_and_evaluates(tmp_path, cli):
    cfg = ControllerConfig(morphology="point", iterations=2, steps_per_iteration=512, eval_every=2,
                           eval_episodes=2, checkpoint_every=1, hidden=(16,))
    GoalController(cfg).learn(run_dir=tmp_path / "c", progress=False)
    policy = load_policy_module(tmp_path / "c" / "checkpoints" / "latest.pt")
    result = reach_accuracy(policy, cfg, episodes=3, max_steps=20)
    assert 0.0 <= result["reach_rate"] <= 1.0
    code, out, err = cli("controller", "evaluate", str(tmp_path / "c"), "--episodes", "2", "--ship",
                         str(tmp_path / "shipped"))
    assert code == 0, err
    assert (tmp_path / "shipped" / "controller.pt").is_file() and "reach_rate" in out
    import json

    info = json.loads((tmp_path / "shipped" / "controller.json").read_text())
    assert info["trained_env_steps"] == 1024 and "reach_accuracy" in info and info["train_seconds"] > 0
    # path following shipped next keeps the reach accuracy measured of the same checkpoint
    code, _, err = cli("controller", "evaluate", str(tmp_path / "c"), "--walks", "--episodes", "1", "--steps", "5",
                       "--ship", str(tmp_path / "shipped"))
    assert code == 0, err
    both = json.loads((tmp_path / "shipped" / "controller.json").read_text())
    assert both["reach_accuracy"] == info["reach_accuracy"] and both["path_following"]["steps"] == 5
    assert "--walks" in both["path_following"]["measured_by"]


def test_a_warm_start_with_another_value_network_loads_the_policy_alone(tmp_path):
    import torch

    first = ControllerConfig(morphology="point", iterations=1, steps_per_iteration=256, eval_every=1,
                             eval_episodes=1, hidden=(16,), value_hidden=(16,))
    GoalController(first).learn(run_dir=tmp_path / "a", progress=False)
    start = str(tmp_path / "a" / "checkpoints" / "latest.pt")
    saved = torch.load(start, weights_only=False)["actor_critic"]

    def warm_started(name: str, **changes) -> dict:
        GoalController(first.replace(iterations=0, init_from=start, **changes)).learn(run_dir=tmp_path / name,
                                                                                      progress=False)
        return torch.load(tmp_path / name / "checkpoints" / "pretrain.pt", weights_only=False)["actor_critic"]

    same = warm_started("same")
    assert same.keys() == saved.keys() and all(torch.equal(saved[k], v) for k, v in same.items())
    with pytest.warns(UserWarning, match="only its policy is loaded"):
        narrower = warm_started("narrower", value_hidden=(8,))
    policy = {k: v for k, v in narrower.items() if k.startswith("policy.")}
    assert policy and all(torch.equal(saved[k], v) for k, v in policy.items())
    assert narrower["value.0.weight"].shape[0] == 8


def test_aim_through_pushes_close_subgoals_out_and_leaves_far_ones():
    """Subgoals closer than min_cells keep their direction at min_cells; farther ones (and min 0) are unchanged;
    torch and numpy agree."""
    import torch

    from xmorph.goals import aim_through

    relative = np.array([[0.1, 0.0], [0.0, -0.2], [0.6, 0.8], [0.0, 0.0]])
    aimed = aim_through(relative, 0.5)
    np.testing.assert_allclose(aimed[:3], [[0.5, 0.0], [0.0, -0.5], [0.6, 0.8]])
    assert np.all(np.isfinite(aimed[3]))
    np.testing.assert_allclose(aim_through(torch.as_tensor(relative), 0.5).numpy(), aimed)
    np.testing.assert_array_equal(aim_through(relative, 0.0), relative)


def test_subgoals_in_a_maze_are_in_line_of_sight():
    """In a maze with walls, the straight way to every subgoal stays on free floor (sampled every 0.05 cells)."""
    task = SubgoalTask(xmorph.make_maze_env("ant", "medium", continuing_task=True), 0.3, 1.0)
    maze = task.maze_env.maze_spec
    for seed in range(20):
        obs, _ = task.reset(seed=seed)
        here, goal = obs["achieved_goal"] / task.cell, obs["desired_goal"] / task.cell
        assert all(maze.is_free(maze.cell_of(here + t * (goal - here))) for t in np.linspace(0, 1, 21))


def test_controller_command_line_round_trips_flags_and_set_fields():
    """The `made_by` line shipped beside a controller rebuilds the config it was trained with, PPO settings
    given by --set included; a field the config lacks is refused."""
    import shlex

    from xmorph.cli import _controller_command, _controller_config, build_parser
    from xmorph.errors import XmorphError

    def parsed(command: str) -> ControllerConfig:
        return _controller_config(build_parser().parse_args(shlex.split(command)[1:]))

    cfg = parsed("xmorph controller train --morphology ant --steps 1000 --seed 4 --maze medium --subgoal-min 0.3 "
                 "--min-log-std -2.3 --ctrl-cost 0.003 --set ppo.target_kl=0.02 --set alive_bonus=0.1")
    assert (cfg.ctrl_cost, cfg.ppo.target_kl, cfg.alive_bonus, cfg.ppo.kl_coef) == (0.003, 0.02, 0.1, 0.0)
    assert parsed(_controller_command(cfg)) == cfg
    assert parsed(_controller_command(ControllerConfig())) == ControllerConfig()
    with pytest.raises(XmorphError, match="ppo.bogus|not a field"):
        parsed("xmorph controller train --set ppo.bogus=1")



class _Chaser:
    """A point mass steered straight at its subgoal: a stand-in for a trained controller."""

    def __init__(self, cell: float):
        self.cell = cell

    def frozen_act(self):
        return lambda obs: np.clip(5 * (obs["desired_goal"] - obs["achieved_goal"]) / self.cell, -1, 1)


def test_path_task_keeps_the_subgoal_ahead_along_a_clear_path_and_pays_progress():
    """Among the medium maze's walls: every segment of the path is in line of sight, the subgoal is `ahead`
    cells further along it than the body, following it is paid and walking away is not."""
    task = PathTask(xmorph.make_maze_env("point", "medium", continuing_task=True), 0.45, 0.45)
    act = _Chaser(task.cell).frozen_act()
    obs, _ = task.reset(seed=1)
    rewards = []
    for _ in range(200):
        ahead = task._point_at(task.progress + 0.45) * task.cell
        np.testing.assert_allclose(obs["desired_goal"], ahead)
        obs, reward, terminated, truncated, info = task.step(act(obs))
        rewards.append(reward)
        assert info["path_progress"] == task.progress
    assert task.progress > 3.0 and sum(rewards) > 10 * task.progress - 1e-6
    maze = task.maze_env.maze_spec
    assert len(task.waypoints) > 4
    assert all(in_line_of_sight(maze, a, b) for a, b in zip(task.waypoints, task.waypoints[1:]))
    np.testing.assert_allclose(task._lengths, np.linalg.norm(np.diff(task.waypoints, axis=0), axis=1))

    obs, _ = task.reset(seed=1)
    away = [task.step(-act(obs))[1] for _ in range(10)]
    assert task.progress == 0.0 and sum(away) <= 10 * 0.05 + 1e-6  # no progress: at most the alive bonus


def test_path_following_measures_falls_and_speed(tmp_path, cli):
    cfg = ControllerConfig(morphology="point", maze="medium")
    result = path_following(_Chaser(1.0), cfg, episodes=2, steps=100)
    assert result["fall_rate"] == 0.0 and result["cells_per_step"] > 0.01
    GoalController(morphology="point", task="path", iterations=1, steps_per_iteration=512, eval_episodes=3,
                   hidden=(16,)).learn(run_dir=tmp_path / "p", progress=False)
    rows = [r for r in (tmp_path / "p" / "metrics.jsonl").read_text().splitlines() if "eval/fall_rate" in r]
    assert len(rows) == 1
    code, out, err = cli("controller", "evaluate", str(tmp_path / "p"), "--walks", "--episodes", "2", "--steps",
                         "50", "--maze", "arena")
    assert code == 0 and "fall_rate" in out and "maze: arena" in out, err
    code, out, err = cli("controller", "evaluate", str(tmp_path / "p"), "--episodes", "2")  # reach, after a path run
    assert code == 0 and "reach_rate" in out, err


def test_a_path_with_an_end_stops_its_subgoal_there_and_pays_reaching_it():
    task = PathTask(xmorph.make_maze_env("point", "medium", continuing_task=True), 0.45, 0.45, path_cells=1.0)
    act = _Chaser(task.cell).frozen_act()
    obs, _ = task.reset(seed=2)
    waited = 0
    for _ in range(300):
        length = sum(task._lengths)
        if task._complete and task.progress > length - 0.45:
            np.testing.assert_allclose(obs["desired_goal"], task.waypoints[-1] * task.cell)  # waits at the end
            waited += 1
        obs, reward, _, _, info = task.step(act(obs))
        if info["paths_done"]:
            break
    assert info["paths_done"] == 1 and waited > 0 and 0.5 - 1e-9 <= length <= 1.5 + 1e-9
    assert reward > 1.0 - 0.1  # the reach bonus, less at most a step's control cost
    np.testing.assert_allclose(task.waypoints[0], obs["achieved_goal"] / task.cell)  # a new path from here
    assert task.progress == 0.0


def test_the_progress_bar_keeps_the_last_evaluation_between_evaluations(tmp_path, monkeypatch):
    import xmorph.rl.algorithm

    shown = []

    class Bar(xmorph.rl.algorithm.tqdm):
        def set_postfix(self, postfix=None, **kwargs):
            shown.append(dict(postfix))
            super().set_postfix(postfix, **kwargs)

    monkeypatch.setattr(xmorph.rl.algorithm, "tqdm", Bar)
    cfg = ControllerConfig(morphology="point", iterations=4, steps_per_iteration=256, eval_every=2,
                           eval_episodes=1, hidden=(16,))
    GoalController(cfg).learn(run_dir=tmp_path / "c", progress=False)
    rates = [p["reach_rate"] for p in shown]
    assert rates[0] == "-" and rates[1] != "-" and rates[2] == rates[1], rates  # evaluated at 2, shown again at 3

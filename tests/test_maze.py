import re
from pathlib import Path

import numpy as np
import pytest

import xmorph
from xmorph.errors import SpecError, XmorphError
from xmorph.maze import get_maze


def test_builtins_listed():
    assert {"umaze", "medium", "large", "arena"} <= set(xmorph.list_mazes())


def test_umaze_start_and_goal_at_the_two_ends():
    maze = get_maze("umaze")
    assert maze.start_cells == [(1, 1)] and maze.goal_cells == [(3, 1)]
    assert maze.shortest_path((1, 1), (3, 1)) == [(1, 1), (1, 2), (1, 3), (2, 3), (3, 3), (3, 2), (3, 1)]


@pytest.mark.parametrize("name", ["umaze", "medium", "large"])
def test_cell_centre_and_cell_of_are_inverse(name):
    maze = get_maze(name)
    for cell in maze.free_cells:
        assert maze.cell_of(maze.cell_center(cell)) == cell
        assert maze.cell_of(maze.cell_center(cell) + 0.49) == cell


def test_cell_centre_matches_gymnasium_robotics_layout():
    from gymnasium_robotics.envs.maze.maze_v4 import Maze as GRMaze

    maze = get_maze("medium")
    gr = GRMaze(maze.gym_map(), maze_size_scaling=4.0, maze_height=0.5)
    for cell in maze.free_cells:
        np.testing.assert_allclose(4.0 * maze.cell_center(cell), gr.cell_rowcol_to_xy(np.array(cell)))


def test_register_maze_in_python_registers_env_ids():
    xmorph.register_maze(name="t_corridor", map=[[1, 1, 1, 1], [1, "r", "g", 1], [1, 1, 1, 1]],
                         max_episode_steps={"default": 50})
    env = xmorph.make_maze_env("point", "t_corridor")
    assert env.spec.id == "xmorph/PointMaze-TCorridor-v0" and env.spec.max_episode_steps == 50
    env.close()


@pytest.mark.parametrize("grid, problem", [
    ([[1, 1], [1]], "row 1"),
    ([[1, 1], [1, 7]], "cell (1, 1)"),
    ([[1, 1], [1, 1]], "no free cell"),
    ([[1, 1, 1, 1, 1], [1, "r", 1, "g", 1], [1, 1, 1, 1, 1]], "no goal cell can be reached"),
    ([[1, 1, 1], [1, "c", 1], [1, 1, 1]], "start cell that differs from a goal cell"),
    ([[1, 1, 1, 1], [1, "r", "g", 0], [1, 1, 1, 1]], "cell (1, 3) is on the map's edge and is 0"),
])
def test_bad_maps_are_rejected_with_the_field(grid, problem):
    with pytest.raises(SpecError, match=re.escape(problem)) as err:
        xmorph.register_maze(name="t_bad", map=grid)
    assert "'map'" in str(err.value)


def test_unknown_maze_lists_known():
    with pytest.raises(XmorphError, match="registered mazes: arena, large, medium.*umaze"):
        get_maze("labyrinth")


def test_a_mazes_preset_settings_sit_over_the_preset_and_under_the_users():
    from xmorph.config import ConfigError
    from xmorph.sail.algorithm import SAIL

    corridor = [[1, 1, 1, 1, 1], [1, "r", 0, "g", 1], [1, 1, 1, 1, 1]]
    presets = {"cross_body": {"ant": {"subgoal_cells": 0.7}, "default": {"subgoal_cells": 0.6}}}
    xmorph.register_maze(name="t_long", map=corridor, presets=presets)
    assert get_maze("t_long").summary()["presets"] == presets
    plain = SAIL(expert="point", imitator="ant", maze="medium").config  # a maze that sets nothing for the ant
    ant = SAIL(expert="point", imitator="ant", maze="t_long").config
    assert ant.preset == "cross_body" and ant.subgoal_cells == 0.7 and ant.min_subgoal_cells == plain.min_subgoal_cells
    assert SAIL(expert="point", imitator="rover", maze="t_long").config.subgoal_cells == 0.6  # the default
    assert SAIL(expert="point", imitator="ant", maze="t_long", subgoal_cells=0.5).config.subgoal_cells == 0.5
    assert SAIL(expert="point", imitator="point", maze="t_long").config.subgoal_cells is None  # another preset
    # the built-in mazes' entries are the ant's alone: another body, a variant of the ant too, keeps the preset's
    # subgoals; the U-maze's are nearer (aimed through as far), the large maze's further
    umaze = SAIL(expert="point", imitator="ant", maze="umaze").config
    assert umaze.subgoal_cells < plain.subgoal_cells and umaze.min_subgoal_cells == plain.min_subgoal_cells
    assert get_maze("large").preset_settings("cross_body", "ant")["subgoal_cells"] > plain.subgoal_cells
    for maze in ("umaze", "large"):
        assert SAIL(expert="point", imitator="rover", maze=maze).config.subgoal_cells == plain.subgoal_cells
        assert SAIL(expert="point", imitator="heavy_ant", maze=maze).config.subgoal_cells == plain.subgoal_cells
    # so is its controller, trained further in the large maze's corridors and shipped beside the maze's YAML
    large_ant = Path(get_maze("large").source).parent / "large" / "ant" / "controller.pt"
    assert SAIL(expert="point", imitator="ant", maze="large").config.controller == str(large_ant)
    assert large_ant.is_file() and SAIL(expert="point", imitator="heavy_ant", maze="large").config.controller == "auto"

    with pytest.raises(SpecError, match="unknown preset 'cross_bodies'"):
        xmorph.register_maze(name="t_typo", map=corridor, presets={"cross_bodies": {"ant": {"subgoal_cells": 0.7}}})
    with pytest.raises(SpecError, match="to morphologies"):
        xmorph.register_maze(name="t_flat", map=corridor, presets={"cross_body": {"subgoal_cells": 0.7}})
    xmorph.register_maze(name="t_field", map=corridor, presets={"cross_body": {"ant": {"subgoal_cell": 0.7}}})
    with pytest.raises(ConfigError, match=r"maze 't_field' .*cross_body setting 'subgoal_cell' is not a SAIL"):
        SAIL(expert="point", imitator="ant", maze="t_field")


def test_a_controller_named_in_a_mazes_yaml_is_read_beside_it(tmp_path):
    import shutil

    from xmorph.controller import shipped_controller
    from xmorph.sail.algorithm import SAIL

    (tmp_path / "t_own").mkdir()
    shutil.copy(shipped_controller("ant"), tmp_path / "t_own" / "ant.pt")
    text = ("name: t_own\nmap: [[1, 1, 1, 1, 1], [1, r, 0, g, 1], [1, 1, 1, 1, 1]]\n"
            "presets:\n  cross_body:\n    ant: {controller: t_own/ant.pt}\n")
    (tmp_path / "t_own.yaml").write_text(text)
    xmorph.register_maze(tmp_path / "t_own.yaml")
    assert SAIL(expert="point", imitator="ant", maze="t_own").config.controller == str(tmp_path / "t_own" / "ant.pt")
    assert SAIL(expert="point", imitator="heavy_ant", maze="t_own").config.controller == "auto"  # the ant's alone
    assert SAIL(expert="point", imitator="ant", maze="t_own", controller="auto").config.controller == "auto"
    # not beside t_own.yaml: a registered maze's folder goes to a suite's workers, which load every YAML in it
    (tmp_path / "gone").mkdir()
    (tmp_path / "gone" / "t_gone.yaml").write_text(text.replace("t_own", "t_gone"))
    with pytest.raises(SpecError, match=r"cross_body\.ant\.controller: .*t_gone/ant\.pt: no such file"):
        xmorph.register_maze(tmp_path / "gone" / "t_gone.yaml")

import gymnasium as gym
import numpy as np
import pytest

import xmorph
from xmorph.demos import collect_demonstrations, load_demos, save_minari
from xmorph.errors import XmorphError
from xmorph.experts import make_expert


@pytest.fixture(scope="module")
def point_demos():
    env = xmorph.make_maze_env("point", "umaze")
    demos = collect_demonstrations(env, make_expert("point", env, noise=0.1, seed=0), 4, seed=0,
                                   progress=False)
    return env, demos


def test_trajectories_keep_states_actions_positions_success(point_demos):
    _, demos = point_demos
    t = demos[0]
    assert len(t.observations) == len(t.actions) + 1 == len(t.positions) == len(t.success)
    np.testing.assert_allclose(t.positions, t.achieved_goals / 1.0)
    assert t.success[-1] and not t.success[0] and t.terminated
    np.testing.assert_allclose(t.states, t.observations)  # the point's observation holds x, y already
    assert t.actions.shape[1] == 2 and np.all(np.abs(t.actions) <= 1.0)


def test_ant_states_include_xy():
    env = xmorph.make_maze_env("ant", "umaze")
    from xmorph.demos import rollout
    from xmorph.rl.policy import RandomPolicy

    t = rollout(env, RandomPolicy(env.action_space, seed=0), seed=0)
    assert t.states.shape[1] == 29
    np.testing.assert_allclose(t.states[:, :2], t.achieved_goals)
    np.testing.assert_allclose(t.positions, t.achieved_goals / 4.0)


def test_minari_round_trip(point_demos, tmp_path):
    env, demos = point_demos
    folder = save_minari(demos, "xmorph/point-umaze-test-v0", env, tmp_path)
    assert (folder / "data" / "main_data.hdf5").is_file()
    back = load_demos(tmp_path)  # the one dataset in the folder
    assert len(back) == len(demos)
    for a, b in zip(demos, back):
        np.testing.assert_allclose(a.observations, b.observations)
        np.testing.assert_allclose(a.actions, b.actions)
        np.testing.assert_allclose(a.positions, b.positions)
        np.testing.assert_array_equal(a.success, b.success)
    import minari

    dataset = minari.MinariDataset(folder / "data")  # plain Minari reads it too
    assert dataset.total_episodes == len(demos)
    with pytest.raises(XmorphError, match="already exists"):
        save_minari(demos, "xmorph/point-umaze-test-v0", env, tmp_path)


def test_reads_d4rl_style_pointmaze_dataset(tmp_path):
    """A dataset shaped like D4RL/pointmaze (gymnasium-robotics PointMaze env, qpos/qvel/goal/success infos)."""
    import gymnasium_robotics
    import minari
    from minari.data_collector import EpisodeBuffer

    gym.register_envs(gymnasium_robotics)
    env = gym.make("PointMaze_UMaze-v3", continuing_task=True)
    obs, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    o, acts, rews, infos = [obs], [], [], [info | {"qpos": obs["observation"][:2], "qvel": obs["observation"][2:]}]
    for _ in range(40):
        a = rng.uniform(-1, 1, 2)
        obs, r, te, tr, info = env.step(a)
        o.append(obs), acts.append(a), rews.append(r)
        infos.append(info | {"qpos": obs["observation"][:2], "qvel": obs["observation"][2:]})
    buf = EpisodeBuffer(observations={k: np.array([x[k] for x in o]) for k in o[0]}, actions=np.array(acts),
                        rewards=rews, terminations=[False] * 40, truncations=[False] * 39 + [True],
                        infos={"success": np.array([i["success"] for i in infos]),
                               "qpos": np.array([i["qpos"] for i in infos]),
                               "qvel": np.array([i["qvel"] for i in infos])})
    import os

    os.environ["MINARI_DATASETS_PATH"] = str(tmp_path)
    try:
        minari.create_dataset_from_buffers("D4RL/pointmaze/umaze-v2", [buf], env="PointMaze_UMaze-v3",
                                           data_format="hdf5", author="test")
        demos = load_demos("D4RL/pointmaze/umaze-v2", expert="point")  # by id, from Minari's root
    finally:
        del os.environ["MINARI_DATASETS_PATH"]
    assert len(demos) == 1 and len(demos[0]) == 40
    np.testing.assert_allclose(demos[0].positions, demos[0].achieved_goals)


def test_dataset_that_does_not_fit_the_expert_says_which(point_demos, tmp_path):
    env, demos = point_demos
    save_minari(demos, "xmorph/point-umaze-fit-v0", env, tmp_path)
    with pytest.raises(XmorphError, match=r"observation has 4 dims and action 2, but expert 'ant' observes 27"):
        load_demos(tmp_path, expert="ant")


def test_missing_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(XmorphError, match="no Minari dataset"):
        load_demos(tmp_path / "nothing-here")


def test_flat_ant_demos_keep_observations_and_state_without_contact_forces(tmp_path):
    """An Ant-v5 dataset keeps the 105-d observations the policy sees; its states are the first 27 (qpos[2:],
    qvel), as `Morphology.task_state_dims` says."""
    from xmorph.demos import rollout
    from xmorph.rl.policy import RandomPolicy

    env = xmorph.make_task_env("ant", max_episode_steps=15)
    policy = RandomPolicy(env.action_space, seed=0)
    demos = [rollout(env, policy, seed=k) for k in range(2)]
    save_minari(demos, "xmorph/ant-flat-test-v0", env, tmp_path)
    loaded = load_demos(tmp_path, expert="ant", flat=True)
    env.close()
    assert len(loaded) == 2 and loaded[0].policy_inputs().shape == (16, 105)
    np.testing.assert_allclose(loaded[0].states, demos[0].observations[:, :27])


def test_a_dataset_with_a_nan_names_the_file_episode_field_and_step(point_demos, tmp_path):
    import dataclasses

    env, demos = point_demos
    observations = demos[1].observations.copy()
    observations[7, 2] = np.nan
    broken = [demos[0], dataclasses.replace(demos[1], observations=observations)]
    folder = save_minari(broken, "xmorph/point-umaze-nan-v0", env, tmp_path)
    with pytest.raises(XmorphError, match=r"episode 1, observations at step 7 is not finite"):
        load_demos(folder)


def test_a_dataset_from_another_maze_is_refused_for_this_one(point_demos, tmp_path):
    from xmorph.tasks import expert_demonstrations

    env, demos = point_demos  # recorded in the U-maze
    folder = save_minari(demos, "xmorph/point-umaze-where-v0", env, tmp_path)
    assert len(load_demos(folder, maze="umaze")) == len(demos)
    with pytest.raises(XmorphError, match="recorded in xmorph/PointMaze-UMaze-v0, not in xmorph/PointMaze-Medium"):
        expert_demonstrations("point", "point", "medium", str(folder), 50, 0.1, 0)

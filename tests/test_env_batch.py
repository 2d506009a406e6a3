"""EnvBatch: envs stepped in lockstep give each env's own `step`, bit for bit."""

import gymnasium as gym
import numpy as np
import pytest

import xmorph
from xmorph.env_batch import EnvBatch


def _plain(env, seed, actions):
    """`actions` in `env` from a reset seeded `seed`, resetting (unseeded) whenever an episode ends."""
    steps, (obs, _) = [], env.reset(seed=seed)
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        steps.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            obs, _ = env.reset()
    return steps


def _batched(batch, seeds, actions):
    steps = [[] for _ in seeds]
    for k, seed in enumerate(seeds):
        batch.reset(k, seed)
    for t in range(len(actions[0])):
        ks = [k for k in range(len(seeds)) if t < len(actions[k])]
        for k, *step, info in zip(ks, *batch.step(ks, np.stack([actions[k][t] for k in ks]))):
            steps[k].append((*step, info))
            if step[2] or step[3]:
                batch.reset(k)
    return steps


def _assert_same(got, want):
    assert len(got) == len(want)
    for (obs, *rest), (obs_w, *rest_w) in zip(got, want):
        for key in obs_w:
            np.testing.assert_array_equal(obs[key], obs_w[key])
        assert [float(rest[0]), bool(rest[1]), bool(rest[2])] == [float(rest_w[0]), bool(rest_w[1]), bool(rest_w[2])]
        assert rest[3] == rest_w[3]  # the info


@pytest.mark.parametrize("body, steps", [("ant", 760), ("point", 420), ("rover", 760)])
def test_a_batch_steps_each_env_as_its_own_step_would(body, steps):
    """Two envs of a body in lockstep (uneven blocks, long enough to end an episode by a flip or the time
    limit, and reset) give exactly the transitions of each env stepped alone with the same seed and actions."""
    rng = np.random.default_rng(0)
    make = lambda: xmorph.make_maze_env(body, "umaze")  # noqa: E731
    env = make()
    actions = [rng.uniform(-1, 1, (n, env.action_space.shape[0])) for n in (steps, steps - 7)]
    batch = EnvBatch([make(), make()])
    assert all(split is not None for split in batch._splits)  # the split path, not the whole-step fallback
    got = _batched(batch, [11, 12], actions)
    batch.close()
    for k, seed in enumerate([11, 12]):
        want = _plain(env, seed, actions[k])
        assert any(terminated or truncated for _, _, terminated, truncated, _ in want)  # through a reset
        _assert_same(got[k], want)
    env.close()


def test_an_env_the_batch_cannot_split_is_stepped_whole():
    """A wrapper the batch does not know (here one that doubles the reward) is stepped by its own `step`."""

    class Doubled(gym.RewardWrapper):
        def reward(self, reward):
            return 2 * reward + 1

    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (50, 2))
    batch = EnvBatch([Doubled(xmorph.make_maze_env("point", "umaze"))])
    assert batch._splits == [None]
    got = _batched(batch, [3], [actions])[0]
    want = _plain(Doubled(xmorph.make_maze_env("point", "umaze")), 3, actions)
    _assert_same(got, want)
    assert {float(r) for _, r, *_ in got} >= {1.0}


@pytest.mark.parametrize("task", ["reach", "path"])
def test_a_controller_task_is_batched_through_its_after_step(task):
    """The controller's task wrappers (subgoals, paths) take part in the split step through `after_step`:
    the same rewards, subgoals and infos as their own `step`, over a time limit and resets."""
    from xmorph.controller import ControllerConfig, make_controller_task

    cfg = ControllerConfig(morphology="point", maze="arena", task=task)
    rng = np.random.default_rng(2)
    actions = [rng.uniform(-1, 1, (n, 2)) for n in (700, 650)]
    batch = EnvBatch([make_controller_task(cfg), make_controller_task(cfg)])
    assert all(split is not None and len(split[1]) == 2 for split in batch._splits)  # time limit, task
    got = _batched(batch, [5, 6], actions)
    for k, seed in enumerate([5, 6]):
        want = _plain(make_controller_task(cfg), seed, actions[k])
        assert any(truncated for _, _, _, truncated, _ in want)
        _assert_same(got[k], want)

"""Collection: the batched collector (envs in parallel threads) against the plain loop."""

import numpy as np
import pytest
import torch

import xmorph
from xmorph.rl.policy import GaussianMLPPolicy
from xmorph.rl.rollout import collect
from xmorph.tasks import MazeTask


@pytest.fixture
def ant_policy():
    torch.manual_seed(0)
    task = MazeTask("ant", "umaze")
    obs, _ = task.env.reset(seed=0)
    policy = GaussianMLPPolicy(len(task.inputs(obs)), task.act_dim, hidden=(32,), cell_size=task.cell_size)
    yield policy, task.inputs
    task.close()


def _fields(rollout):
    return [rollout.obs, rollout.next_obs, rollout.actions, rollout.log_probs, rollout.rewards, rollout.terminated,
            rollout.episode_end, rollout.failed]


def test_batched_collection_gives_the_plain_loops_transitions_block_by_block(ant_policy):
    """Three ant envs stepped in parallel threads give exactly what the plain loop gives stepping the same envs
    one after another with the same draws: the same transitions, in env order."""
    policy, inputs = ant_policy
    envs = [xmorph.make_maze_env("ant", "umaze") for _ in range(3)]
    batched = collect(envs, policy, 700, np.random.default_rng(5), inputs)
    rng = np.random.default_rng(5)
    blocks = [collect(xmorph.make_maze_env("ant", "umaze"), policy, size, rng, inputs) for size in (234, 233, 233)]
    assert len(batched.actions) == 700 and {233, 466, 699} <= set(np.flatnonzero(batched.episode_end).tolist())
    for got, *want in zip(_fields(batched), *(_fields(b) for b in blocks)):
        np.testing.assert_array_equal(got, np.concatenate(want))
    assert batched.successes == [s for b in blocks for s in b.successes]
    # one env is the plain loop, whatever the list's length says
    one = collect(envs[:1], policy, 300, np.random.default_rng(2), inputs)
    plain = collect(envs[0], policy, 300, np.random.default_rng(2), inputs)
    for got, want in zip(_fields(one), _fields(plain)):
        np.testing.assert_array_equal(got, want)


def test_a_run_collecting_in_two_envs_repeats_itself(tmp_path):
    """`num_envs` reaches the collection of a training run, and a seed still fixes the run."""
    from xmorph.baselines.dense_ppo import PPO

    curves = []
    for k in range(2):
        model = PPO(morphology="point", maze="umaze", iterations=2, steps_per_iteration=256, num_envs=2,
                    hidden=(16,), eval_every=2, eval_episodes=1, seed=3)
        model.learn(run_dir=tmp_path / f"run{k}", progress=False)
        assert len(model.collect_envs) == 2 and model.env_steps == 512
        curves.append([r.get("reward_mean") for r in model.run.metrics()])
    assert curves[0] == curves[1]


def test_blocks_shorter_than_an_episode_are_warned_of_once(tmp_path):
    """steps_per_iteration / num_envs under the time limit cuts every episode short: a warning, once."""
    import warnings

    from xmorph.baselines.dense_ppo import PPO

    limit = xmorph.make_maze_env("point", "umaze").spec.max_episode_steps
    model = PPO(morphology="point", maze="umaze", steps_per_iteration=limit, num_envs=2, hidden=(16,))
    model.build(tmp_path / "short")
    with pytest.warns(UserWarning, match=f"{limit // 2} steps per env and iteration .* time limit of {limit}"):
        model.collect_envs
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.collect_envs  # made once, warned once
        whole = PPO(morphology="point", maze="umaze", steps_per_iteration=2 * limit, num_envs=2, hidden=(16,))
        whole.build(tmp_path / "whole")
        assert len(whole.collect_envs) == 2  # blocks that hold an episode: no warning

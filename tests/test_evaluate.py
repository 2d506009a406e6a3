import numpy as np
import pytest

import xmorph
from xmorph.evaluate import evaluate_policy, plot_trajectories, wilson_interval
from xmorph.experts import make_expert
from xmorph.rl.policy import Actor, GaussianMLPPolicy, RandomPolicy, load_policy, save_policy


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    lo, hi = wilson_interval(100, 100)
    assert lo == pytest.approx(0.9630, abs=1e-4) and hi == 1.0
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)


def test_evaluate_expert_and_random_differ():
    env = xmorph.make_maze_env("point", "umaze")
    good = evaluate_policy(make_expert("point", env, seed=0), env, episodes=10, progress=False)
    bad = evaluate_policy(RandomPolicy(env.action_space, seed=0), env, episodes=10, progress=False)
    assert good.success_rate == 1.0 and good.success_ci95[0] > 0.65
    assert good.mean_steps_to_goal is not None and 50 < good.mean_steps_to_goal < 300
    assert good.mean_return == pytest.approx(1.0)  # sparse reward: 1 on the step that succeeds
    assert bad.success_rate <= 0.2 and bad.mean_length == 300
    # the point cannot flip: an episode that fails runs out of time
    assert good.timeout_rate == 0.0 and bad.timeout_rate == pytest.approx(1.0 - bad.success_rate)
    assert "out of time" in bad.summary() and bad.to_dict()["timeout_rate"] == bad.timeout_rate


def test_plot_writes_png(tmp_path):
    env = xmorph.make_maze_env("point", "medium")
    result = evaluate_policy(make_expert("point", env, seed=0), env, episodes=3, progress=False)
    png = plot_trajectories(env.unwrapped.maze_spec, result.trajectories, tmp_path / "t.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_saved_policy_checkpoint_reloads_identically(tmp_path):
    env = xmorph.make_maze_env("ant", "umaze")
    torch_policy = GaussianMLPPolicy(obs_dim=31, act_dim=8, hidden=(32, 32), cell_size=4.0)
    path = save_policy(torch_policy, tmp_path / "policy.pt")
    policy = load_policy(path)
    obs, _ = env.reset(seed=0)
    torch_action, _ = Actor(torch_policy).predict(obs)
    np.testing.assert_allclose(policy(obs), torch_action, rtol=1e-5, atol=1e-6)  # numpy f64 vs torch f32
    result = evaluate_policy(policy, env, episodes=2, progress=False)
    assert result.episodes == 2


def test_frozen_act_equals_predict_and_predict_takes_batches():
    env = xmorph.make_maze_env("ant", "umaze")
    policy = GaussianMLPPolicy(obs_dim=31, act_dim=8, hidden=(32, 32), cell_size=4.0, activation="relu")
    obs, _ = env.reset(seed=0)
    action, state = Actor(policy).predict(obs)
    np.testing.assert_allclose(policy.frozen_act()(obs), action, atol=1e-5)
    assert state is None
    batch = {k: np.stack([v, v + 1.0]) for k, v in obs.items()}  # as a vectorised env passes them
    actions, _ = Actor(policy).predict(batch)
    assert actions.shape == (2, 8)
    np.testing.assert_allclose(actions[0], action, atol=1e-6)
    sampled, _ = Actor(policy).predict(obs, deterministic=False)
    assert sampled.shape == (8,) and not np.allclose(sampled, action)


def test_a_time_limit_too_short_for_the_body_is_warned_once(recwarn):
    """The point expert needs about 150 steps across the U-maze; a maze that gives it 60 scores every episode
    a failure, and says why."""
    import gymnasium as gym

    from xmorph.registration import env_id

    maze = xmorph.register_maze(name="umaze_short_limit", map=[list(row) for row in xmorph.get_maze("umaze").map],
                                max_episode_steps={"default": 60})
    env = gym.make(env_id("point", maze.name))
    for _ in range(2):
        result = evaluate_policy(make_expert("point", env, seed=0), env, episodes=5, progress=False)
    assert result.success_rate == 0.0 and result.timeout_rate == 1.0
    messages = [str(w.message) for w in recwarn if "time limit may be too short" in str(w.message)]
    assert len(messages) == 1 and "60 steps" in messages[0], messages
    recwarn.clear()
    env = xmorph.make_maze_env("point", "umaze")  # long enough for the expert; a random walk gets nowhere
    evaluate_policy(make_expert("point", env, seed=0), env, episodes=3, progress=False)
    evaluate_policy(RandomPolicy(env.action_space, seed=0), env, episodes=3, progress=False)
    assert not [str(w.message) for w in recwarn if "time limit" in str(w.message)]


def test_episodes_on_two_envs_at_once_are_those_on_one():
    """Parallel evaluation runs episode k (seed 10 000 + k) on whichever env is free: every trajectory, and so
    the summary, is the one env's, in the same order."""
    policy = Actor(GaussianMLPPolicy(obs_dim=31, act_dim=8, hidden=(32, 32), cell_size=4.0, activation="relu"))
    one = evaluate_policy(policy, xmorph.make_maze_env("ant", "umaze"), episodes=4, progress=False)
    two = evaluate_policy(policy, [xmorph.make_maze_env("ant", "umaze") for _ in range(2)], episodes=4,
                          progress=False)
    assert two.to_dict() == one.to_dict() and len(two.trajectories) == 4
    for a, b in zip(one.trajectories, two.trajectories):
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.actions, b.actions)

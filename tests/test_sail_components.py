"""Each SAIL component against a known answer."""

import numpy as np
import pytest
import torch

import xmorph
from xmorph.sail.critic import WassersteinCritic
from xmorph.sail.inverse import InverseDynamics, transitions
from xmorph.rl.ppo import gae, gaussian_kl, gaussian_log_prob
from xmorph.sail.prior import ActionPrior
from xmorph.sail.spaces import StateSpace
from xmorph.sail.vae import StatePredictor, lookahead_pairs


def _linear_sequences(n_seq=40, length=60, seed=0):
    """s_{t+1} = A s_t with A a slow rotation with slight decay."""
    rng = np.random.default_rng(seed)
    th = 0.1
    A = 0.99 * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    seqs = []
    for _ in range(n_seq):
        s = [rng.uniform(-2, 2, 2)]
        for _ in range(length - 1):
            s.append(A @ s[-1])
        seqs.append(np.array(s, dtype=np.float32))
    return seqs, A


@pytest.mark.parametrize("kind", ["vae", "mlp"])
def test_state_predictor_learns_a_linear_transition(kind):
    seqs, A = _linear_sequences()
    f = StatePredictor(2, kind=kind, beta=0.01, hidden=64, latent_dim=16, lookahead=1)
    losses = f.fit(seqs, epochs=60, batch_size=128, seed=0)
    assert losses[-1] < 0.5 * losses[0]
    test, _ = _linear_sequences(n_seq=5, seed=1)
    s = torch.as_tensor(np.concatenate([t[:-1] for t in test]))
    truth = s.numpy() @ A.T
    err = np.abs(f(s).numpy() - truth).mean()
    step = np.abs(truth - s.numpy()).mean()
    assert err < 0.2 * step  # far better than predicting "no change"


def test_lookahead_predicts_k_steps():
    seqs, A = _linear_sequences()
    f = StatePredictor(2, kind="mlp", hidden=64, lookahead=5)
    f.fit(seqs, epochs=60, batch_size=128, seed=0)
    s = torch.as_tensor(seqs[0][:30])
    truth = s.numpy() @ np.linalg.matrix_power(A, 5).T
    assert np.abs(f(s).numpy() - truth).mean() < 0.05


def test_past_a_demonstrations_end_the_target_is_its_goal():
    """A demonstration ends as it enters the goal region: k steps from its end, the lookahead target is the
    goal (given), not the last state, so f does not learn to stop short of the goal."""
    path = np.stack([np.arange(6.0), np.zeros(6)], axis=1)
    goal = np.array([6.5, 0.0])
    _, staying = lookahead_pairs([path], 3)
    _, to_goal = lookahead_pairs([path], 3, goals=[goal])
    np.testing.assert_array_equal(staying[:, 0], [3, 4, 5, 5, 5, 5])
    np.testing.assert_array_equal(to_goal[:, 0], [3, 4, 5, 6.5, 6.5, 6.5])
    np.testing.assert_array_equal(path[:, 0], np.arange(6.0))  # the demonstration itself is untouched
    # a goal-space f (context = the goal) is fitted on those targets: near the end it heads for the goal
    f = StatePredictor(2, kind="mlp", hidden=32, lookahead=3, context_dim=2)
    rng = np.random.default_rng(0)
    paths = [np.stack([np.linspace(0, 5, 20), np.full(20, y)], axis=1) for y in rng.uniform(-1, 1, 20)]
    f.fit(paths, epochs=150, contexts=[np.repeat([[5.5, p[0, 1]]], 20, 0) for p in paths], seed=0)
    end = torch.tensor([[5.0, 0.0]])
    assert float(f(end, torch.tensor([[5.5, 0.0]]))[0, 0]) > 5.2  # on towards the goal, not staying at 5


def _point_transitions(steps, seed):
    env = xmorph.make_maze_env("point", "medium")
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    S, A = [obs["observation"]], []
    segs = []
    for _t in range(steps):
        a = rng.uniform(-1, 1, 2)
        obs, _, term, trunc, _ = env.step(a)
        S.append(obs["observation"]), A.append(a)
        if term or trunc:
            segs.append((np.array(S), np.array(A)))
            obs, _ = env.reset()
            S, A = [obs["observation"]], []
    segs.append((np.array(S), np.array(A)))
    return segs


def test_inverse_dynamics_recovers_point_actions():
    space = StateSpace.full(4)
    train_segs, test_segs = _point_transitions(20_000, 0), _point_transitions(2000, 1)
    g = InverseDynamics(4, 2, space, hidden=128)
    s, t, a = transitions([x for x, _ in train_segs], [y for _, y in train_segs], space, k=1)
    g.fit_normalizers(s)
    g.add(s, t, a)
    g.update(3000, 256, np.random.default_rng(0))
    s, t, a = transitions([x for x, _ in test_segs], [y for _, y in test_segs], space, k=1)
    # Away from walls and the speed limit the action is identifiable from (s, s'); measure it there.
    free = (np.abs(s[:, 2:]) < 4.5).all(1) & (np.abs(t[:, 2:]) < 4.5).all(1)
    err = np.abs(g(torch.as_tensor(s[free]).float(), torch.as_tensor(t[free]).float()).detach().numpy() - a[free])
    assert err.mean() < 0.1, err.mean()  # actions span [-1, 1]: random guessing gives 0.67


def test_gaussian_kl_matches_torch_distributions():
    gen = torch.Generator().manual_seed(0)
    mp, mq = torch.randn(64, 6, generator=gen), torch.randn(64, 6, generator=gen)
    sp, sq = torch.rand(64, 6, generator=gen) + 0.05, torch.rand(64, 6, generator=gen) + 0.05
    ours = gaussian_kl(mp, sp, mq, sq)
    ref = torch.distributions.kl_divergence(torch.distributions.Normal(mp, sp),
                                            torch.distributions.Normal(mq, sq)).sum(-1)
    torch.testing.assert_close(ours, ref, rtol=1e-5, atol=1e-5)
    a = torch.randn(64, 6, generator=gen)
    torch.testing.assert_close(gaussian_log_prob(a, mp, sp.log()),
                               torch.distributions.Normal(mp, sp).log_prob(a).sum(-1), rtol=1e-5, atol=1e-5)


def _w_estimate(shift: float, seed: int = 0) -> tuple[float, WassersteinCritic, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    expert = rng.normal(0.0, 1.0, (4000, 1)).astype(np.float32)
    imitator = rng.normal(shift, 1.0, (4000, 1)).astype(np.float32)
    torch.manual_seed(seed)
    critic = WassersteinCritic(1, hidden=(64, 64), lr=1e-3, gp_weight=10.0)
    w = critic.fit(expert, imitator, steps=400, batch_size=1024, seed=seed)
    return w, critic, expert, imitator


def test_critic_orders_and_approximates_1d_wasserstein():
    # Two unit Gaussians shifted by d are at Wasserstein-1 distance exactly d.
    estimates = {d: _w_estimate(d)[0] for d in (0.5, 1.0, 2.0)}
    assert estimates[0.5] < estimates[1.0] < estimates[2.0]
    for d, w in estimates.items():
        assert abs(w - d) < 0.25 * d + 0.1, estimates


def test_reward_is_higher_on_expert_like_states():
    _, critic, expert, imitator = _w_estimate(2.0)
    assert float(critic.reward(expert).mean()) > float(critic.reward(imitator).mean()) + 1.0
    # Centred on the expert mean: expert states earn about zero on average.
    assert abs(float(critic.reward(expert).mean())) < 1e-4


def test_gae_bootstraps_truncation_but_not_termination():
    rewards = np.array([1.0, 1.0, 1.0], np.float32)
    values = np.zeros(3, np.float32)
    next_values = np.array([0.0, 10.0, 10.0], np.float32)
    # Step 1 ends the first episode by the time limit (bootstrap 10), step 2 terminates (no bootstrap).
    adv, ret = gae(rewards, values, next_values, terminated=np.array([0, 0, 1], np.float32),
                   episode_end=np.array([0, 1, 1], np.float32), gamma=0.5, lam=1.0)
    np.testing.assert_allclose(ret, [1 + 0.5 * 0 + 0.5 * (1 + 0.5 * 10), 1 + 0.5 * 10, 1.0])


def test_action_prior_is_inverse_of_prediction():
    space = StateSpace.full(2)
    f = StatePredictor(2, kind="mlp", hidden=8)
    g = InverseDynamics(2, 2, space, hidden=8)
    prior = ActionPrior(f, g, space, sigma=0.3)
    s = torch.randn(5, 2)
    torch.testing.assert_close(prior.mean(s), g(s, f(s)).clamp(-1, 1))
    dist = prior.distribution(s)
    assert torch.allclose(dist.stddev, torch.full((5, 2), 0.3))


@pytest.mark.parametrize("min_subgoal_cells, gain", [(0.0, 1.0), (0.5, 0.7)])
def test_subgoal_policy_is_the_prior_at_the_start_and_survives_a_checkpoint(tmp_path, min_subgoal_cells, gain):
    """SubgoalPolicy = controller copy steered at f(p, goal): its mean equals g(s, f(s, goal)) of the prior (also
    with close subgoals aimed through, and with a controller shipped at a gain), its numpy copy equals its torch
    forward, and policy_entry/policy_from_entry rebuild it exactly."""
    from xmorph.rl.policy import GaussianMLPPolicy, policy_entry, policy_from_entry
    from xmorph.sail.inverse import GoalControllerInverse
    from xmorph.sail.prior import ActionPrior
    from xmorph.sail.spaces import StateSpace
    from xmorph.sail.subgoal_policy import SubgoalPolicy

    torch.manual_seed(0)
    body, cell = 5, 4.0
    controller = GaussianMLPPolicy(body + 2, 3, hidden=(16, 16), cell_size=cell, activation="relu",
                                   goal_input="relative")
    controller.normalizer.fit(np.random.default_rng(0).normal(size=(100, body + 2)))
    x = torch.as_tensor(np.random.default_rng(2).normal(size=(8, body + 2)), dtype=torch.float32)
    with torch.no_grad():
        at_one = controller(x)[0]
        controller = policy_from_entry(policy_entry(controller.with_gain(gain)))  # the gain is saved
        torch.testing.assert_close(controller(x)[0], gain * at_one)
    np.testing.assert_allclose(controller.numpy_mean()(x.numpy().astype(np.float64)), gain * at_one.numpy(),
                               atol=1e-5)
    f = StatePredictor(2, lookahead=3, context_dim=2, hidden=16, latent_dim=8)
    rng = np.random.default_rng(1)
    paths = [np.cumsum(rng.normal(0, 0.05, (40, 2)), axis=0) for _ in range(4)]
    f.fit(paths, epochs=3, contexts=[np.repeat(p[-1:], len(p), 0) for p in paths])
    g = GoalControllerInverse(controller, body + 2, 3, cell, goal_in_observation=False,
                              min_subgoal_cells=min_subgoal_cells)
    prior = ActionPrior(f, g, StateSpace.goal(cell), sigma=0.2, low=None, high=None)
    policy = SubgoalPolicy.from_parts(controller, f, obs_dim=body + 4, sigma=0.2,
                                      min_subgoal_cells=min_subgoal_cells)

    obs, pos, goal = rng.normal(size=(64, body)), rng.normal(size=(64, 2)), rng.normal(size=(64, 2))
    inputs = torch.as_tensor(np.concatenate([obs, pos, goal], axis=1), dtype=torch.float32)
    states = torch.as_tensor(np.concatenate([pos * cell, obs], axis=1), dtype=torch.float32)
    with torch.no_grad():
        mean, log_std = policy(inputs)
    torch.testing.assert_close(mean, prior.mean(states, inputs[:, -2:]), atol=1e-5, rtol=1e-4)
    torch.testing.assert_close(log_std.exp(), torch.full_like(mean, 0.2))
    np.testing.assert_allclose(policy.numpy_mean()(inputs.numpy().astype(np.float64)), mean.numpy(), atol=1e-5)
    rebuilt = policy_from_entry(policy_entry(policy))
    with torch.no_grad():
        torch.testing.assert_close(rebuilt(inputs)[0], mean)
    assert rebuilt.controller.action_gain == gain
    # the copy trains, the shipped controller (the prior) does not move
    before = [p.clone() for p in controller.parameters()]
    policy(inputs)[0].pow(2).sum().backward()
    torch.optim.SGD(policy.parameters(), lr=0.1).step()
    assert all(torch.equal(a, b) for a, b in zip(before, controller.parameters()))
    assert all(p.grad is None for p in policy.predictor.parameters())


def test_a_failure_counts_as_staying_failed_for_ever():
    """collect() marks episodes that end without success (a flipped ant) as failed, and absorb_failures turns
    such a step's reward r into r / (1 - gamma), the return of receiving r at every later step."""
    from xmorph.goals import flatten_goal_obs
    from xmorph.registration import make_maze_env
    from xmorph.rl.ppo import ActorCritic
    from xmorph.rl.rollout import absorb_failures, collect

    env = make_maze_env("ant", "umaze")
    ac = ActorCritic(31, 8, hidden=(8,), cell_size=4.0, init_log_std=0.5)  # wide noise: the ant soon flips
    r = collect(env, ac.policy, 1500, np.random.default_rng(0), lambda o: flatten_goal_obs(o, 4.0))
    assert r.failed.sum() >= 1
    assert r.env_seconds > 0  # the env's share of the collection's time is measured
    np.testing.assert_array_equal(r.failed, r.terminated)  # nothing reached the goal, every termination failed
    rewards = np.array([-1.0, -1.0, 2.0], np.float32)
    np.testing.assert_allclose(absorb_failures(rewards, np.array([0, 1, 0]), 0.99), [-1.0, -100.0, 2.0], rtol=1e-6)


@pytest.mark.parametrize("kind, context_dim, residual", [("vae", 0, True), ("vae", 2, True), ("vae", 2, False),
                                                         ("mlp", 0, False), ("mlp", 2, True)])
def test_numpy_state_predictor_equals_torch(kind, context_dim, residual):
    rng = np.random.default_rng(0)
    f = StatePredictor(3, kind=kind, hidden=16, latent_dim=8, context_dim=context_dim, residual=residual)
    paths = [np.cumsum(rng.normal(0, 0.1, (30, 3)), axis=0) for _ in range(3)]
    f.fit(paths, epochs=2, contexts=[rng.normal(size=(30, context_dim)) for _ in paths])
    s, c = rng.normal(size=(5, 3)), rng.normal(size=(5, context_dim))
    want = f(torch.as_tensor(s, dtype=torch.float32), torch.as_tensor(c, dtype=torch.float32) if context_dim else None)
    np.testing.assert_allclose(f.numpy_forward()(s, c if context_dim else None), want.numpy(), atol=1e-5)


def test_numpy_mlp_folds_the_affine_maps_and_chained_layers_exactly():
    from xmorph.rl.nets import mlp, numpy_mlp

    torch.manual_seed(0)
    first, second = mlp(3, 4, [5], activation=torch.nn.Tanh).double(), mlp(4, 2, [6]).double()
    scale, shift = np.array([2.0, 0.5, -1.0]), np.array([0.1, -0.3, 2.0])
    out_scale, out_shift = np.array([3.0, 0.2]), np.array([-1.0, 0.5])
    x = np.random.default_rng(0).normal(size=(7, 3))
    with torch.no_grad():
        want = second(first(torch.as_tensor(x * scale + shift))).numpy() * out_scale + out_shift
    got = numpy_mlp([first, second], inputs=(scale, shift), output=(out_scale, out_shift),
                    dtype=np.float64)(x)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    assert numpy_mlp(first)(x).dtype == np.float32  # torch's own precision, by default


def test_final_approach_makes_the_goal_the_subgoal_near_it():
    rng = np.random.default_rng(0)
    f = StatePredictor(2, hidden=16, latent_dim=8, context_dim=2, final_approach_cells=0.5)
    paths = [np.cumsum(rng.normal(0, 0.1, (30, 2)), axis=0) for _ in range(3)]
    f.fit(paths, epochs=2, contexts=[np.repeat(p[-1:], len(p), 0) for p in paths])
    plain = StatePredictor(**{**f.kwargs, "final_approach_cells": 0.0})
    plain.load_state_dict(f.state_dict())
    s = np.array([[0.0, 0.0], [0.0, 0.0]])
    goal = np.array([[0.3, 0.2], [2.0, 0.0]])  # the first within 0.5 cells, the second not
    got = f(torch.as_tensor(s, dtype=torch.float32), torch.as_tensor(goal, dtype=torch.float32)).numpy()
    learnt = plain(torch.as_tensor(s, dtype=torch.float32), torch.as_tensor(goal, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(got[0], goal[0], atol=1e-6)
    np.testing.assert_allclose(got[1], learnt[1], atol=1e-6)
    assert not np.allclose(learnt[0], goal[0], atol=1e-3)  # the rule, not f, put the subgoal on the goal
    np.testing.assert_allclose(f.numpy_forward()(s, goal), got, atol=1e-5)
    with pytest.raises(ValueError, match="goal space"):
        StatePredictor(3, context_dim=2, final_approach_cells=0.5)


def test_target_kl_stops_the_epochs_of_a_runaway_update():
    from xmorph.rl.ppo import ActorCritic, Batch, PPOConfig, ppo_update

    def update(target_kl):
        torch.manual_seed(0)
        ac = ActorCritic(3, 2, hidden=(16,))
        ac.policy.normalizer.fit(np.random.default_rng(0).standard_normal((100, 3)))
        n = 512
        gen = torch.Generator().manual_seed(0)
        obs = torch.randn(n, 3, generator=gen)
        with torch.no_grad():
            mean, log_std = ac.policy(obs)
            actions = mean + log_std.exp() * torch.randn(n, 2, generator=gen)
            log_probs = gaussian_log_prob(actions, mean, log_std)
        batch = Batch(obs=obs, actions=actions, log_probs=log_probs,
                      advantages=torch.randn(n, generator=gen), returns=torch.zeros(n),
                      prior_mean=torch.zeros(n, 2), prior_std=torch.ones(n, 2))
        cfg = PPOConfig(lr=1e-2, epochs=10, minibatch_size=64, kl_coef=0.0, target_kl=target_kl)
        opt = torch.optim.Adam(ac.parameters(), lr=cfg.lr)
        return ppo_update(ac, opt, batch, cfg, torch.Generator().manual_seed(1))

    free, limited = update(None), update(0.01)
    assert free["ppo_epochs"] == 10 and free["approx_kl"] > 0.015  # the large step size does run away
    assert limited["ppo_epochs"] < 10 and limited["approx_kl"] < free["approx_kl"]


def test_a_linear_learning_rate_schedule_anneals_to_zero_over_the_run():
    from xmorph.errors import XmorphError
    from xmorph.rl.ppo import ActorCritic, Batch, PPOConfig, ppo_update, progress_remaining

    assert [progress_remaining(i, 4) for i in (1, 2, 4)] == [1.0, 0.75, 0.25]
    assert PPOConfig(lr=1e-3, lr_schedule="linear").learning_rate(0.25) == pytest.approx(2.5e-4)
    assert PPOConfig(lr=1e-3).learning_rate(0.25) == 1e-3
    with pytest.raises(XmorphError, match="lr_schedule"):
        PPOConfig(lr_schedule="cosine")

    torch.manual_seed(0)
    ac = ActorCritic(3, 2, hidden=(16,))
    n = 64
    obs = torch.randn(n, 3)
    with torch.no_grad():
        mean, log_std = ac.policy(obs)
        log_probs = gaussian_log_prob(mean + 0.1, mean, log_std)
    batch = Batch(obs=obs, actions=mean + 0.1, log_probs=log_probs,
                  advantages=torch.randn(n), returns=torch.ones(n), prior_mean=torch.zeros(n, 2),
                  prior_std=torch.ones(n, 2))
    cfg = PPOConfig(lr=1e-3, epochs=1, minibatch_size=64, lr_schedule="linear")
    opt = torch.optim.Adam(ac.parameters(), lr=cfg.lr)
    ppo_update(ac, opt, batch, cfg, torch.Generator().manual_seed(1), progress=0.5)
    assert opt.param_groups[0]["lr"] == pytest.approx(5e-4)
    before = [p.detach().clone() for p in ac.parameters()]
    ppo_update(ac, opt, batch, cfg, torch.Generator().manual_seed(1), progress=0.0)  # lr 0: nothing moves
    assert all(torch.equal(b, p) for b, p in zip(before, ac.parameters()))


def test_policy_average_is_an_exponential_moving_average_of_the_weights():
    from xmorph.errors import XmorphError
    from xmorph.rl.policy import GaussianMLPPolicy
    from xmorph.rl.ppo import PolicyAverage, PPOConfig

    torch.manual_seed(0)
    policy = GaussianMLPPolicy(3, 2, hidden=(8,))
    same = PolicyAverage(policy, 0.0)
    assert same.policy is policy and not same.averaging  # decay 0 deploys the trained policy itself
    average = PolicyAverage(policy, 0.75)
    average.restart(policy)
    start = [p.detach().clone() for p in policy.parameters()]
    with torch.no_grad():
        for p in policy.parameters():
            p.add_(1.0)
        policy.normalizer.mean.fill_(5.0)
    average.update(policy)
    for avg, s in zip(average.policy.parameters(), start, strict=True):
        torch.testing.assert_close(avg, s + 0.25)  # 0.75 x old + 0.25 x new
    assert torch.equal(average.policy.normalizer.mean, policy.normalizer.mean)  # buffers are copied
    average.restart(policy)
    assert all(torch.equal(a, p) for a, p in zip(average.policy.parameters(), policy.parameters(), strict=True))
    with pytest.raises(XmorphError, match="average_decay"):
        PPOConfig(average_decay=1.0)

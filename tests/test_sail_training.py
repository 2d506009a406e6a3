"""SAIL end to end on point -> point in the U-maze: learning, resume, ablation switches."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from xmorph.assets import EXPERTS_DIR
from xmorph.goals import flatten_goal_obs
from xmorph.rl.nets import as_tensor
from xmorph.rl.ppo import PPOConfig
from xmorph.config import load_preset
from xmorph.controller import GoalController
from xmorph.runs import Run
from xmorph.sail.algorithm import SAIL, SAILConfig

# A deliberately weak prior (5 demonstrations, a 2k-step exploration for g, no demonstration actions for g,
# one-step prediction) so that the online phase has something to fix.
WEAK_PRIOR = dict(expert="point", imitator="point", maze="umaze", num_demos=5, inverse_from_demos=False,
                  explore_steps=2000, lookahead=1, hidden=(64, 64), value_warmup=2, eval_episodes=20)


def _evals(run_dir):
    rows = [json.loads(x) for x in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return rows[0]["init/success_rate"], [r["eval/success_rate"] for r in rows if "eval/success_rate" in r], rows


def test_point_imitating_point_improves_on_its_pretrained_policy(tmp_path):
    SAIL(SAILConfig(**WEAK_PRIOR, iterations=6, eval_every=3, seed=0)).learn(run_dir=tmp_path / "run", progress=False)
    init, evals, _ = _evals(tmp_path / "run")
    final = evals[-1]
    assert final > init and (final >= init + 0.3 or final >= 0.9), (init, evals)


@pytest.mark.parametrize("average_decay", [0.0, 0.5])
def test_resume_after_a_kill_gives_the_same_result(tmp_path, monkeypatch, average_decay):
    cfg = SAILConfig(**{**WEAK_PRIOR, "explore_steps": 500, "eval_episodes": 3}, iterations=4,
                     steps_per_iteration=512, eval_every=2, checkpoint_every=2, predictor_epochs=5,
                     inverse_pretrain_updates=100, pretrain_updates=100, seed=3,
                     ppo=PPOConfig(average_decay=average_decay))
    SAIL(cfg).learn(run_dir=tmp_path / "straight", progress=False)

    original = SAIL._collect

    def killed_in_iteration_3(self, rng):
        if self.iteration == 3:
            raise KeyboardInterrupt  # as if the process died mid-iteration, after the checkpoint at 2
        return original(self, rng)

    monkeypatch.setattr(SAIL, "_collect", killed_in_iteration_3)
    with pytest.raises(KeyboardInterrupt):
        SAIL(cfg).learn(run_dir=tmp_path / "killed", progress=False)
    monkeypatch.setattr(SAIL, "_collect", original)
    SAIL().learn(run_dir=tmp_path / "killed", resume=True, progress=False)

    a = torch.load(tmp_path / "straight" / "checkpoints" / "latest.pt", weights_only=False)
    b = torch.load(tmp_path / "killed" / "checkpoints" / "latest.pt", weights_only=False)
    assert a["iteration"] == b["iteration"] == 4
    for key in a["actor_critic"]:
        torch.testing.assert_close(a["actor_critic"][key], b["actor_critic"][key], rtol=0, atol=0)
    for key in a["policy"]["state_dict"]:  # the deployed policy, the average if there is one
        torch.testing.assert_close(a["policy"]["state_dict"][key], b["policy"]["state_dict"][key], rtol=0, atol=0)
    averaged = a["policy"]["state_dict"]["mean.0.weight"]
    trained = a["actor_critic"]["policy.mean.0.weight"]
    assert torch.equal(averaged, trained) == (average_decay == 0.0)
    _, _, rows_a = _evals(tmp_path / "straight")
    _, _, rows_b = _evals(tmp_path / "killed")
    strip = lambda rows: [{k: v for k, v in r.items() if "seconds" not in k} for r in rows]  # noqa: E731
    assert strip(rows_a) == strip(rows_b)
    # with an average deployed, the last policy is scored beside it at the end
    assert ("eval_last_policy/success_rate" in rows_a[-1]) == (average_decay > 0)


TINY = dict(WEAK_PRIOR, explore_steps=300, iterations=1, steps_per_iteration=256, predictor_epochs=2,
            inverse_pretrain_updates=20, pretrain_updates=20, eval_every=1, eval_episodes=1, value_warmup=0)


@pytest.mark.parametrize("switches", [
    {"predictor": "mlp"},
    {"use_wasserstein": False},
    {"use_kl": False},
    {"use_wasserstein": False, "use_kl": False},
    {"beta": 0.2, "sigma": 0.3, "kl_coef": 0.1, "lookahead": 3},
    {"state_space": "goal"},
])
def test_ablation_switches_run(tmp_path, switches):
    metrics = SAIL(SAILConfig(**{**TINY, **switches})).learn(run_dir=tmp_path / "run", progress=False).run.metrics()[-1]
    assert metrics["step"] == 1 and np.isfinite(metrics["policy_loss"])
    if switches.get("use_kl") is False:
        assert Run(tmp_path / "run", resume=True).config["ppo"]["kl_coef"] == 0.0
    if switches.get("use_wasserstein") is False:
        assert metrics["reward_mean"] == 0.0


def test_train_command_same_body(cli, tmp_path):
    small = ["predictor_epochs=5", "inverse_pretrain_updates=50", "pretrain_updates=50", "explore_steps=1000"]
    code, out, err = cli("train", "--expert", "point", "--imitator", "point", "--iterations", "1",
                         "--num-demos", "3", "--runs-dir", str(tmp_path), "--name", "r", "--no-wasserstein",
                         *[arg for s in small for arg in ("--set", s)])
    assert code == 0, err
    assert (tmp_path / "r" / "config.yaml").is_file() and (tmp_path / "r" / "checkpoints" / "latest.pt").is_file()
    assert Run(tmp_path / "r", resume=True).config["predictor_epochs"] == 5
    code, out, err = cli("evaluate", str(tmp_path / "r"), "--episodes", "2")
    assert code == 0, err
    assert "success" in out


@pytest.mark.parametrize("maze", ["umaze", "medium", "large"])
def test_cross_morphology_sail_with_a_goal_controller(tmp_path, maze):
    """Point demonstrations, an ant imitator, a (tiny, untrained) ant controller as g: the pipeline runs in
    every built-in maze, writes a run folder and evaluates."""
    GoalController(morphology="ant", iterations=1, steps_per_iteration=256, eval_every=10**6,
                   hidden=(16,)).learn(run_dir=tmp_path / "ctl", progress=False)
    cfg = SAILConfig(expert="point", imitator="ant", maze=maze, num_demos=3, lookahead=50,
                     controller=str(tmp_path / "ctl" / "checkpoints" / "latest.pt"), explore_steps=256,
                     iterations=1, steps_per_iteration=256, predictor_epochs=2, inverse_pretrain_updates=5,
                     pretrain_updates=5, inverse_updates=5, eval_every=1, eval_episodes=1, hidden=(32,),
                     value_warmup=0)
    metrics = SAIL(cfg).learn(run_dir=tmp_path / "run", progress=False).run.metrics()[-1]
    assert metrics["step"] == 1 and np.isfinite(metrics["wasserstein"])
    run = Run(tmp_path / "run", resume=True)
    assert run.config["state_space"] == "goal" and run.config["policy"] == "subgoal"
    assert "eval/success_rate" in metrics and (tmp_path / "run" / "checkpoints" / "pretrained.pt").is_file()


def test_cross_morphology_prior_moves_the_ant_towards_its_first_subgoal(tmp_path):
    """The pre-trained prior (the shipped ant controller following the point-trained predictor's subgoals) moves
    the ant towards the first subgoal; random actions do not. Same start states, 40 steps each."""
    from xmorph.registration import make_maze_env

    trainer = SAIL(expert="point", imitator="ant", maze="umaze", num_demos=10, predictor_epochs=30, seed=0)
    assert trainer.config.preset == "cross_body"
    trainer.build(tmp_path / "run")
    trainer.pretrain_state_predictor()
    prior = trainer.prior_policy()
    env = make_maze_env("ant", "umaze")
    cell = env.unwrapped.cell_size
    rng = np.random.default_rng(0)

    def closing(policy_of_subgoal) -> float:
        gains = []
        for episode in range(5):
            obs, _ = env.reset(seed=100 + episode)
            x = as_tensor(flatten_goal_obs(obs, cell)[None])
            subgoal = trainer.prior.target(as_tensor(trainer.task.state(obs)[None]), trainer._goals(x))[0].numpy()
            start = obs["achieved_goal"] / cell
            direction = (subgoal - start) / np.linalg.norm(subgoal - start)
            for _ in range(40):
                obs, _, terminated, truncated, _ = env.step(policy_of_subgoal(obs, subgoal))
                if terminated or truncated:
                    break
            # progress along the way to the first subgoal: the prior re-predicts its subgoal every step and walks
            # on through the first one (0.4 cells ahead), so the distance left to it says little after 40 steps
            gains.append(float((obs["achieved_goal"] / cell - start) @ direction))
        return float(np.mean(gains))

    towards = closing(lambda obs, sub: prior(obs))  # g(s, f(s, goal)), re-predicting the subgoal every step
    random = closing(lambda obs, sub: rng.uniform(-1, 1, 8))
    assert towards > random + 0.25, (towards, random)  # measured: 0.44 cells against 0.04


def test_sail_on_a_standard_gymnasium_task_with_a_mismatched_body(tmp_path):
    """The dynamics-mismatch path: demonstrations of the standard swimmer on Swimmer-v5 (a random policy stands in
    for the expert here), a light swimmer imitating them on its own Swimmer-v5, full-state SAIL; it runs and
    scores by return."""
    from xmorph.demos import load_demos, rollout, save_minari
    from xmorph.registration import make_task_env

    env = make_task_env("swimmer")
    rng = np.random.default_rng(0)
    demos = [rollout(env, lambda obs: rng.uniform(-1, 1, 2), seed=k) for k in range(2)]
    folder = save_minari(demos, "test/swimmer-v0", env, tmp_path / "data")
    back = load_demos(folder, expert="swimmer", flat=True)
    assert len(back) == 2 and back[0].states.shape == (1001, 8)
    np.testing.assert_allclose(back[0].states, demos[0].observations)
    cfg = SAIL(expert="swimmer", imitator="light_swimmer", maze=None, demos=str(folder), iterations=2,
                steps_per_iteration=256, explore_steps=256, predictor_epochs=2, inverse_pretrain_updates=5,
                pretrain_updates=5, inverse_updates=5, eval_every=1, eval_episodes=1, hidden=(16,),
                value_warmup=0).config
    metrics = SAIL(cfg).learn(run_dir=tmp_path / "run", progress=False).run.metrics()[-1]
    assert metrics["step"] == 2 and np.isfinite(metrics["eval/mean_return"])
    config = Run(tmp_path / "run", resume=True).config
    # a mismatch body's preset, recorded in the resolved config: it explores by BC, starts from the baselines'
    # policy std, pre-trains g on 50k steps and weighs the KL prior at 0.1
    assert config["state_space"] == "full" and config["preset"] == "mismatch_body"
    for key, value in load_preset("mismatch_body").items():
        assert config[key] == (256 if key == "explore_steps" else value), key  # the test's own explore_steps
    assert config["ppo"]["kl_coef"] == 0.1
    assert SAIL(expert="point", imitator="point").config.sigma == 0.1
    chosen = SAIL(expert="swimmer", imitator="light_swimmer", maze=None, demos="d", sigma=0.2).config
    assert chosen.sigma == 0.2 and chosen.explore_steps == 50_000  # a keyword wins over the preset's value
    point = SAIL(expert="point", imitator="point").config
    assert point.preset == "none" and point.explore_steps == 20_000 and point.pretrain_rounds == 0
    assert point.kl_coef == point.ppo.kl_coef == 1.0
    # a SAILConfig is taken as written: no preset
    assert SAIL(SAILConfig(expert="swimmer", imitator="light_swimmer", maze=None, demos="d")).config.sigma == 0.1
    assert SAIL(expert="point", imitator="point", use_kl=False).config.ppo.kl_coef == 0.0
    with pytest.raises(Exception, match="kl_coef must be >= 0"):
        SAILConfig(expert="point", imitator="point", kl_coef=-1.0).resolved()
    with pytest.raises(Exception, match="explore_steps must be >= 0"):
        SAILConfig(expert="point", imitator="point", explore_steps=-1).resolved()
    with pytest.raises(Exception, match="needs demos"):
        SAILConfig(expert="swimmer", imitator="light_swimmer", maze=None).resolved()
    with pytest.raises(Exception, match="final_approach_cells needs the goal space"):
        SAILConfig(expert="point", imitator="point", final_approach_cells=0.5).resolved()  # full state space



@pytest.fixture(scope="module")
def swimmer_expert_demos(tmp_path_factory) -> str:
    """Two episodes of the committed swimmer expert on its own body, as a Minari dataset folder."""
    from xmorph.demos import collect_demonstrations, save_minari
    from xmorph.experts.trained import load_expert_policy
    from xmorph.registration import make_task_env

    env = make_task_env("swimmer")
    demos = collect_demonstrations(env, load_expert_policy(EXPERTS_DIR / "swimmer" / "expert.zip"), 2,
                                   only_successful=False, progress=False)
    return str(save_minari(demos, "test/swimmer-expert-v0", env, tmp_path_factory.mktemp("data")))


def test_bc_exploration_reaches_the_states_a_mismatch_body_must_learn_g_in(tmp_path, swimmer_expert_demos):
    """g of a heavy swimmer learnt from random actions never sees it swim (with the previous swimmer expert its
    init scored 1.6 against 137.9 with BC exploration, see `SAILConfig.explore`); exploring by a BC policy of the
    committed swimmer expert's demonstrations does: the explored states move forward at about half the expert's
    speed (the heavier body is slower), random ones barely move."""
    speeds = {}
    for explore in ("random", "bc"):
        cfg = dict(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=swimmer_expert_demos, seed=0,
                         explore=explore, explore_steps=1000, inverse_pretrain_updates=5, hidden=(64, 64))
        trainer = SAIL(cfg)
        trainer.build(tmp_path / explore)
        trainer.pretrain_inverse_dynamics()
        speeds[explore] = float(trainer._explored_states[:, 3].mean())  # x velocity of the tip
        trainer.task.close()
    expert_speed = float(np.concatenate([d.states[:, 3] for d in trainer.demos]).mean())
    assert speeds["bc"] > 0.35 * expert_speed > 0.05 and abs(speeds["random"]) < 0.1 * expert_speed, (speeds,
                                                                                                       expert_speed)


def test_an_unclipped_prior_learns_and_proposes_actions_outside_the_box(tmp_path, swimmer_expert_demos):
    """`clip_prior=False`: g learns from exploration's actions as drawn (the swimmer expert's BC policy plus
    sigma noise leaves [-1, 1] often, the env clips them) and the prior's mean may leave the box; by default both
    stay inside it, and the env sees the same clipped actions either way."""
    outside, explored = {}, {}
    for clip in (True, False):
        cfg = dict(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=swimmer_expert_demos, seed=0,
                         explore_steps=1000, inverse_pretrain_updates=300, predictor_epochs=5, hidden=(64, 64),
                         clip_prior=clip)
        trainer = SAIL(cfg)
        trainer.build(tmp_path / f"clip{clip}")
        trainer.pretrain_state_predictor()
        trainer.pretrain_inverse_dynamics()
        replay = trainer.inverse.replay
        explored[clip] = trainer._explored_states
        with torch.no_grad():
            prior = trainer.prior.mean(as_tensor(trainer._explored_states), None).numpy()
        outside[clip] = (float((np.abs(replay.actions[:replay.size]) > 1.0).mean()),
                         float((np.abs(prior) > 1.0).mean()))
        trainer.task.close()
    np.testing.assert_array_equal(explored[True], explored[False])  # same draws, same clipped actions applied
    assert outside[True] == (0.0, 0.0), outside
    assert outside[False][0] > 0.1 and outside[False][1] > 0.05, outside


def test_dagger_rounds_fit_the_policy_to_the_prior_where_the_policy_goes(tmp_path, swimmer_expert_demos):
    """`pretrain_rounds`: fit to the prior only at the expert's and the exploration's states, the pre-trained
    policy drifts from the prior on the states it reaches itself; with DAgger rounds it follows the prior there."""
    errors, steps = {}, {}
    for rounds in (0, 2):
        cfg = dict(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=swimmer_expert_demos, seed=0,
                         explore_steps=1000, inverse_pretrain_updates=300, predictor_epochs=5, pretrain_updates=300,
                         hidden=(64, 64), pretrain_rounds=rounds, pretrain_round_steps=1000)
        trainer = SAIL(cfg)
        trainer.build(tmp_path / f"r{rounds}")
        trainer.pretrain_state_predictor()
        trainer.pretrain_inverse_dynamics()
        trainer.pretrain_policy()
        steps[rounds] = trainer.pretrain_env_steps
        act = trainer.ac.policy.frozen_act()
        segments, obs = trainer._explore(1000, np.random.default_rng(7), act)
        states = np.concatenate([s[:-1] for s, _ in segments])
        with torch.no_grad():
            prior = trainer.prior.mean(as_tensor(states), None)
            errors[rounds] = float((trainer.ac.policy(as_tensor(obs))[0] - prior).pow(2).mean())
        trainer.task.close()
    assert steps[2] == steps[0] + 2000
    assert errors[2] < 0.5 * errors[0], errors


def test_a_transition_critic_tells_how_the_body_moves_not_only_where_it_is(tmp_path, swimmer_expert_demos):
    """`critic_input='transition'`: phi scores consecutive state pairs. The expert's demonstrations played
    backwards visit the same states (a state critic cannot separate them) but not the same transitions."""
    gaps = {}
    for critic_input in ("state", "transition"):
        cfg = dict(expert="swimmer", imitator="light_swimmer", maze=None, demos=swimmer_expert_demos, seed=0,
                         critic_input=critic_input, explore_steps=256, inverse_pretrain_updates=5,
                         predictor_epochs=1, pretrain_updates=5, hidden=(16,), explore="random",
                         pretrain_rounds=0, steps_per_iteration=256, critic_steps=5)  # the critic is tested
        trainer = SAIL(cfg)
        trainer.build(tmp_path / critic_input)
        trainer.pretrain_state_predictor()
        expert = trainer.expert_critic_inputs
        backwards = np.concatenate([
            trainer._expert_critic_inputs(dataclasses.replace(d, observations=d.observations[::-1].copy()))
            for d in trainer.demos])
        torch.manual_seed(0)
        gaps[critic_input] = trainer.critic.fit(expert, backwards, steps=300, batch_size=512, seed=0)
        trainer.pretrain_inverse_dynamics()
        trainer.pretrain_policy()
        rollout = trainer._collect(np.random.default_rng(0))
        rewards, _ = trainer._rewards(rollout, torch.Generator().manual_seed(0))
        assert rewards.shape == (len(rollout.actions),) and np.isfinite(rewards).all()
        trainer.task.close()
    assert expert.shape[1] == 16  # the transition critic's input: (s, s') of the 8-d swimmer state
    assert gaps["transition"] > 0.5 and gaps["state"] < 0.1, gaps
    with pytest.raises(Exception, match="critic_input must be"):
        SAILConfig(expert="point", imitator="point", critic_input="action").resolved()


def test_a_reward_that_turns_nan_stops_training_with_the_iteration_and_the_last_checkpoint(tmp_path, monkeypatch,
                                                                                           cli):
    """Non-finite training is an error, not a result: the run stops at the iteration, names the component and
    the last good checkpoint, and the command exits 1."""
    original = SAIL._rewards

    def nan_at_3(self, rollout, gen):
        rewards, metrics = original(self, rollout, gen)
        return (rewards * np.nan if self.iteration == 3 else rewards), metrics

    monkeypatch.setattr(SAIL, "_rewards", nan_at_3)
    code, _, err = cli("train", "--expert", "point", "--imitator", "point", "--iterations", "4", "--num-demos", "2",
                       "--runs-dir", str(tmp_path), "--name", "r", *[f"--set={k}={v}" for k, v in dict(
                           explore_steps=200, steps_per_iteration=128, predictor_epochs=1, inverse_pretrain_updates=5,
                           pretrain_updates=5, eval_episodes=1, hidden=[16], checkpoint_every=2).items()])
    assert code == 1 and "iteration 3: reward is not finite" in err and "step_000000002.pt" in err, err
    assert [r["step"] for r in Run(tmp_path / "r", resume=True).metrics()] == [0, 1, 2]


def test_a_run_killed_before_its_first_checkpoint_starts_again_without_its_rows(tmp_path, monkeypatch):
    """Killed after logging its init (step 0) but before the first checkpoint was written: resumed, it goes on
    from its pre-training checkpoint and its metrics read 0, 1, ... once each."""
    cfg = SAILConfig(**{**TINY, "iterations": 2, "checkpoint_every": 1})
    original = SAIL._save

    def killed_while_saving(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(SAIL, "_save", killed_while_saving)
    with pytest.raises(KeyboardInterrupt):
        SAIL(cfg).learn(run_dir=tmp_path / "r", progress=False)
    monkeypatch.setattr(SAIL, "_save", original)
    SAIL().learn(run_dir=tmp_path / "r", resume=True, progress=False)
    assert [r["step"] for r in Run(tmp_path / "r", resume=True).metrics()] == [0, 1, 2]


@pytest.mark.parametrize("stage, explore", [("inverse", "random"), ("policy", "random"), ("inverse", "bc")])
def test_a_run_killed_in_pretraining_resumes_at_the_step_it_was_in(tmp_path, monkeypatch, stage, explore):
    """Killed inside a pre-training step: resumed, it does not redo the steps before it, and it ends as a run
    never interrupted (with explore='bc' the inverse step builds a network from torch's global generator, which
    the step before it moved)."""
    cfg = SAILConfig(**{**TINY, "iterations": 2, "checkpoint_every": 1, "explore": explore})
    SAIL(cfg).learn(run_dir=tmp_path / "straight", progress=False)
    calls = []
    originals = {name: getattr(SAIL, f"pretrain_{name}") for name in
                 ("state_predictor", "inverse_dynamics", "policy")}

    def counted(name):
        def step(self):
            calls.append(name)
            if name.startswith(stage) and calls.count(name) == 1:
                raise KeyboardInterrupt  # as if the process died in this step
            return originals[name](self)
        return step

    for name in originals:
        monkeypatch.setattr(SAIL, f"pretrain_{name}", counted(name))
    with pytest.raises(KeyboardInterrupt):
        SAIL(cfg).learn(run_dir=tmp_path / "killed", progress=False)
    assert (tmp_path / "killed" / "checkpoints" / "pretrain.pt").is_file()
    done_before = list(calls)
    SAIL().learn(run_dir=tmp_path / "killed", resume=True, progress=False)
    resumed = calls[len(done_before):]
    assert resumed == [n for n in originals if n not in done_before or n.startswith(stage)], resumed
    assert not (tmp_path / "killed" / "checkpoints" / "pretrain.pt").exists()  # the first checkpoint replaced it
    a = torch.load(tmp_path / "straight" / "checkpoints" / "latest.pt", weights_only=False)
    b = torch.load(tmp_path / "killed" / "checkpoints" / "latest.pt", weights_only=False)
    for part in ("actor_critic", "predictor", "inverse", "critic"):
        for key in a[part]:
            torch.testing.assert_close(a[part][key], b[part][key], rtol=0, atol=0)
    assert b["pretrain_env_steps"] == a["pretrain_env_steps"]
    _, _, rows_a = _evals(tmp_path / "straight")
    _, _, rows_b = _evals(tmp_path / "killed")
    strip = lambda rows: [{k: v for k, v in r.items() if "seconds" not in k} for r in rows]  # noqa: E731
    assert strip(rows_a) == strip(rows_b)

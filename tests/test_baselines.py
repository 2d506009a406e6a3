"""Baselines on xmorph's own policy, PPO and evaluation."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import xmorph
from xmorph.baselines.bc import BCConfig, behavioural_cloning
from xmorph.demos import collect_demonstrations
from xmorph.errors import XmorphError
from xmorph.evaluate import evaluate_policy
from xmorph.experts import make_expert
from xmorph.rl.ppo import ActorCritic


def test_behavioural_cloning_learns_the_point_expert():
    """BC on 20 scripted point demonstrations in the U-maze: the untrained policy never reaches the goal, the
    cloned one does in most of 20 held-out episodes."""
    torch.manual_seed(0)
    env = xmorph.make_maze_env("point", "umaze")
    demos = collect_demonstrations(env, make_expert("point", env, noise=0.1, seed=0), 20, seed=0, progress=False)
    ac = ActorCritic(8, 2, hidden=(64, 64), cell_size=1.0)
    ac.policy.normalizer.fit(np.concatenate([d.policy_inputs() for d in demos]))
    before = evaluate_policy(ac.policy.frozen_act(), env, episodes=20, progress=False).success_rate
    losses = behavioural_cloning(demos, ac, BCConfig(updates=3000))
    after = evaluate_policy(ac.policy.frozen_act(), env, episodes=20, progress=False).success_rate
    assert losses[-1] < 0.5 * losses[0]
    assert before <= 0.2 and after >= 0.7, (before, after)


def test_vae_bc_acts_by_its_encoders_mean_folded_into_the_policy(monkeypatch):
    """VAE-BC (Table 4) fits a beta-VAE to the point's actions; the deployed policy is one MLP whose output is
    exactly the decoder at the encoder's mean, and it learns: the loss falls and it crosses the U-maze."""
    from xmorph.baselines import bc

    torch.manual_seed(0)
    env = xmorph.make_maze_env("point", "umaze")
    demos = collect_demonstrations(env, make_expert("point", env, noise=0.1, seed=0), 20, seed=0, progress=False)
    cfg = BCConfig(updates=1200, hidden=(64, 64), vae_beta=0.001)
    ac = ActorCritic(8, 2, hidden=cfg.policy_hidden, cell_size=1.0)
    before = evaluate_policy(ac.policy.frozen_act(), env, episodes=20, progress=False).success_rate
    fitted = []
    real_fold = bc.ActionVAE.fold_into
    monkeypatch.setattr(bc.ActionVAE, "fold_into", lambda self, mean: (fitted.append(self), real_fold(self, mean)))
    losses = behavioural_cloning(demos, ac, cfg)
    x = ac.policy.normalizer(torch.as_tensor(np.concatenate([d.policy_inputs() for d in demos[:2]]),
                                             dtype=torch.float32))
    with torch.no_grad():
        mu = fitted[0].encoder(x)[:, :bc.ActionVAE.latent_dim]
        torch.testing.assert_close(ac.policy.mean(x), fitted[0].decoder(mu), rtol=1e-5, atol=1e-5)
    assert cfg.policy_hidden == (64, 64, 64, 64) and losses[-1] < 0.5 * losses[0]
    after = evaluate_policy(ac.policy.frozen_act(), env, episodes=20, progress=False).success_rate
    assert before <= 0.2 and after >= 0.7, (before, after)
    with pytest.raises(Exception, match="vae_beta"):
        BCConfig(vae_beta=-1.0)


def test_behavioural_cloning_refuses_another_action_space():
    env = xmorph.make_maze_env("point", "umaze")
    demos = collect_demonstrations(env, make_expert("point", env, seed=0), 1, seed=0, progress=False)
    with pytest.raises(XmorphError, match="action space"):
        behavioural_cloning(demos, ActorCritic(31, 8, hidden=(8,)), BCConfig(updates=1))


def test_gail_runs_resumes_and_bc_init_starts_from_bc(tmp_path):
    """BC-initialised GAIL on point demonstrations: it starts where BC ends, trains, and resumes."""
    from xmorph.baselines.gail import BCGAIL
    from xmorph.runs import Run

    model = BCGAIL(num_demos=10, bc_updates=2000, iterations=2, steps_per_iteration=512, disc_steps=5,
                   hidden=(64, 64), eval_every=1, eval_episodes=10, checkpoint_every=1, value_warmup=5)
    assert model.config.bc_init
    model.learn(run_dir=tmp_path / "run", progress=False)

    rows = Run(tmp_path / "run", resume=True).metrics()
    assert rows[0]["init/success_rate"] >= 0.7  # BC-initialised: the point already reaches the goal
    assert np.isfinite(rows[-1]["disc_loss"])
    run = Run(tmp_path / "run", resume=True, tensorboard=False)
    run.update_config({**run.config, "iterations": 3})  # one more iteration, continued from the checkpoint
    more = BCGAIL().learn(run_dir=tmp_path / "run", resume=True, progress=False)
    steps = [r["step"] for r in Run(tmp_path / "run", resume=True).metrics()]
    assert more.iteration == 3 and steps == [0, 1, 2, 3]
    model.learn(4 * 512, progress=False)  # learn again: trains on in the same run folder
    assert [r["step"] for r in Run(tmp_path / "run", resume=True).metrics()] == [0, 1, 2, 3, 4]


def test_gail_deploys_the_average_of_its_policies_and_resumes_with_it(tmp_path):
    """With ppo.average_decay the checkpoint's policy (what a suite scores) is the average, not the last policy;
    the average is checkpointed and resumed with the rest."""
    import torch

    from xmorph.baselines.gail import GAIL
    from xmorph.runs import Run

    last = GAIL(num_demos=3, iterations=2, steps_per_iteration=256, disc_steps=2, hidden=(16, 16), eval_every=1,
                eval_episodes=2, checkpoint_every=1, value_warmup=0,
                ppo={"average_decay": 0.5}).learn(run_dir=tmp_path / "run", progress=False).run.metrics()[-1]
    assert "eval_last_policy/success_rate" in last
    state = torch.load(tmp_path / "run" / "checkpoints" / "latest.pt", weights_only=False)
    deployed = state["policy"]["state_dict"]["mean.0.weight"]
    assert torch.equal(deployed, state["policy_average"]["mean.0.weight"])
    assert not torch.equal(deployed, state["actor_critic"]["policy.mean.0.weight"])
    run = Run(tmp_path / "run", resume=True, tensorboard=False)
    run.update_config({**run.config, "iterations": 3})
    assert GAIL().learn(run_dir=tmp_path / "run", resume=True, progress=False).iteration == 3


def test_airl_on_a_gymnasium_task_and_refused_in_a_maze(tmp_path, random_flat_dataset):
    from xmorph.baselines.airl import AIRL

    folder = random_flat_dataset("swimmer")
    metrics = AIRL(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=str(folder), iterations=1,
                   steps_per_iteration=256, disc_steps=3, hidden=(16,), eval_every=1,
                   eval_episodes=1).learn(run_dir=tmp_path / "run", progress=False).run.metrics()[-1]
    assert np.isfinite(metrics["eval/mean_return"]) and np.isfinite(metrics["disc_loss"])
    # the ant's policy sees 105 entries, its state (the discriminator's input) is 27 of them
    folder = random_flat_dataset("ant", steps=30)
    metrics = AIRL(expert="ant", imitator="light_ant", maze=None, demos=str(folder), iterations=1,
                   steps_per_iteration=128, disc_steps=2, hidden=(16,), eval_every=1,
                   eval_episodes=1).learn(run_dir=tmp_path / "ant-run", progress=False).run.metrics()[-1]
    assert np.isfinite(metrics["disc_loss"])
    with pytest.raises(XmorphError, match="AIRL"):
        AIRL().learn(run_dir=tmp_path / "maze", progress=False)
    assert not (tmp_path / "maze").exists()  # refused before a run folder was made


@pytest.mark.parametrize("method", ["gail", "airl"])
def test_adversarial_rewards_absorb_a_failure_like_sails(method, tmp_path, random_flat_dataset):
    """A step that ends its episode in a failure (a fall) is worth its reward for ever after, r / (1 - gamma),
    with `absorbing_failures` (as in SAIL); other steps keep the discriminator's reward."""
    from xmorph.methods import method_class
    from xmorph.rl.nets import as_tensor
    from xmorph.rl.rollout import Rollout

    folder = random_flat_dataset("swimmer", steps=20)
    rng = np.random.default_rng(0)
    s = as_tensor(rng.standard_normal((3, 8)))
    z = np.zeros(3, np.float32)
    rollout = Rollout(obs=z, next_obs=z, actions=rng.uniform(-1, 1, (3, 2)).astype(np.float32),
                      log_probs=np.full(3, -1.0, np.float32), rewards=z, terminated=np.array([0, 1, 0], np.float32),
                      episode_end=np.array([0, 1, 1], np.float32), successes=[False],
                      failed=np.array([0.0, 1.0, 0.0]), states=s.numpy(), next_states=(s + 0.1).numpy())
    rewards = {}
    cls = method_class(method)
    for absorbing in (True, False):
        trainer = cls(expert="swimmer", imitator="swimmer", maze=None, demos=str(folder), hidden=(16,),
                      absorbing_failures=absorbing, disc_steps=0)
        trainer.build(tmp_path / f"run-{absorbing}")  # seeded: the same discriminator
        rewards[absorbing], _ = trainer._rewards(rollout, torch.Generator().manual_seed(0))
    np.testing.assert_allclose(rewards[True], rewards[False] * np.array([1.0, 1.0 / (1 - trainer.config.ppo.gamma), 1.0]),
                               rtol=1e-5)
    assert abs(rewards[False][1]) > 1e-6  # the test can tell the two apart
    # by default only AIRL absorbs: GAIL's reward is positive, so a fall's reward for ever would pay falling
    assert cls.absorbs_failures == (method == "airl")


def test_gail_discriminator_rewards_expert_like_pairs_more():
    """Trained on expert (s, a) against shifted pairs, the GAIL reward ranks the expert's pairs higher."""
    from xmorph.baselines.gail import GAILDiscriminator

    torch.manual_seed(0)
    disc = GAILDiscriminator(3, 2, (32, 32))
    expert_s, expert_a = torch.randn(512, 3), torch.full((512, 2), 0.5)
    other_s, other_a = torch.randn(512, 3) + 1.5, torch.full((512, 2), -0.5)
    disc.state_norm.fit(torch.cat([expert_s, other_s]))
    opt = torch.optim.Adam(disc.parameters(), lr=1e-3)
    z = torch.zeros(512)
    for _ in range(200):
        le, lo = disc.logits(expert_s, expert_a, expert_s, z, z), disc.logits(other_s, other_a, other_s, z, z)
        loss = torch.nn.functional.softplus(-le).mean() + torch.nn.functional.softplus(lo).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert disc.reward(expert_s, expert_a, expert_s, z, z).mean() > disc.reward(other_s, other_a, other_s, z, z).mean() + 1.0


def test_expert_train_then_demos_from_it(cli, tmp_path):
    """`xmorph expert train` (SB3, a tiny budget) writes expert.zip and its measured return; `xmorph demos
    --expert-policy` records its episodes on Swimmer-v5 as a flat Minari dataset that SAIL and GAIL read."""
    import json

    from xmorph.demos import load_demos

    code, out, err = cli("expert", "train", "--morphology", "swimmer", "--algo", "ppo", "--steps", "256",
                         "--out", str(tmp_path / "expert"), "--set", "gamma=0.999", "--set", "n_steps=128")
    assert code == 0, err
    info = json.loads((tmp_path / "expert" / "expert.json").read_text())
    assert info["algorithm"] == "ppo" and info["task"] == "Swimmer-v5" and "mean_return" in info["evaluation"]
    assert info["algorithm_kwargs"] == {"gamma": 0.999, "n_steps": 128} and "--set gamma=0.999" in info["made_by"]
    code, out, err = cli("demos", "--expert", "swimmer", "--expert-policy", str(tmp_path / "expert" / "expert.zip"),
                         "-n", "2", "--out", str(tmp_path / "data"))
    assert code == 0, err
    demos = load_demos(tmp_path / "data", expert="swimmer", flat=True)
    assert len(demos) == 2 and demos[0].states.shape[1] == 8
    code, out, err = cli("evaluate", str(tmp_path / "expert" / "expert.zip"), "--morphology", "light_swimmer",
                         "--episodes", "1", "--out", str(tmp_path / "eval"))
    assert code == 0 and "return" in out, err
    assert json.loads((tmp_path / "eval" / "evaluation.json").read_text())["morphology"] == "light_swimmer"


def test_expert_training_checkpoints_and_resumes(tmp_path, capsys):
    """`train_expert` keeps a checkpoint (model, SAC replay buffer, state) in <out>/training/; resume=True continues
    from its step count with the replay buffer restored; other settings or a forgotten --resume are refused."""
    import json

    from stable_baselines3 import SAC

    from xmorph.errors import XmorphError
    from xmorph.experts.trained import train_expert

    out = tmp_path / "expert"
    kwargs = {"learning_starts": 50, "batch_size": 32, "buffer_size": 1000}
    train_expert("swimmer", "sac", steps=230, out=out, episodes=1, checkpoint_every=100, **kwargs)
    assert json.loads((out / "training" / "state.json").read_text())["num_timesteps"] == 230
    with pytest.raises(XmorphError, match="--resume"):
        train_expert("swimmer", "sac", steps=300, out=out, episodes=1, checkpoint_every=100, **kwargs)
    with pytest.raises(XmorphError, match="other settings"):
        train_expert("swimmer", "sac", steps=300, seed=1, out=out, episodes=1, resume=True, **kwargs)
    capsys.readouterr()
    train_expert("swimmer", "sac", steps=300, out=out, episodes=1, checkpoint_every=100, resume=True, **kwargs)
    assert "at 230 of 300 steps" in capsys.readouterr().out
    assert json.loads((out / "training" / "state.json").read_text())["num_timesteps"] == 300
    model = SAC.load(out / "training" / "model.zip", device="cpu")
    model.load_replay_buffer(out / "training" / "replay_buffer.pkl")
    assert model.num_timesteps == 300 and model.replay_buffer.size() == 300


def test_expert_train_resumes_by_folder_with_its_own_settings(cli, tmp_path):
    """`xmorph expert train --resume DIR` is spelled as `xmorph train --resume RUN`: the folder alone says what to
    continue (body, algorithm, seed, --set); --steps extends it; other settings beside --resume are refused."""
    import json

    out = tmp_path / "expert"
    code, _, err = cli("expert", "train", "--morphology", "swimmer", "--steps", "120", "--out", str(out),
                       "--checkpoint-every", "60", "--set", "learning_starts=50", "--set", "batch_size=32",
                       "--set", "buffer_size=1000")
    assert code == 0, err
    code, _, err = cli("expert", "train", "--resume", str(out), "--morphology", "swimmer")
    assert code == 2 and "drop --morphology" in err
    code, out_text, err = cli("expert", "train", "--resume", str(out), "--steps", "180")
    assert code == 0, err
    assert "at 120 of 180 steps" in out_text
    info = json.loads((out / "expert.json").read_text())
    assert info["steps"] == 180 and info["algorithm_kwargs"]["batch_size"] == 32
    code, _, err = cli("expert", "train", "--resume", str(tmp_path / "nothing"))
    assert code == 2 and "no expert run to resume" in err


def test_expert_policy_activation_is_named_in_yaml(cli, tmp_path):
    """`--set policy_kwargs={activation_fn: relu}` (RL Zoo's MuJoCo settings) builds SB3's policy with nn.ReLU; an
    unknown name is a one-line error."""
    import json

    from stable_baselines3 import PPO

    out = tmp_path / "expert"
    code, _, err = cli("expert", "train", "--morphology", "hopper", "--algo", "ppo", "--steps", "64", "--out",
                       str(out), "--set", "n_steps=64", "--set", "batch_size=32", "--normalize-rewards",
                       "--set", "policy_kwargs={activation_fn: relu, net_arch: [16]}")
    assert code == 0, err
    assert PPO.load(out / "expert.zip", device="cpu").policy.activation_fn.__name__ == "ReLU"
    info = json.loads((out / "expert.json").read_text())  # rewards scaled in training only: nothing to apply
    assert info["normalize_rewards"] and not (out / "obs_normalization.npz").exists()
    code, _, err = cli("expert", "train", "--morphology", "hopper", "--algo", "ppo", "--steps", "64", "--out",
                       str(tmp_path / "x"), "--set", "policy_kwargs={activation_fn: swish}")
    assert code == 2 and "activation_fn 'swish'" in err


def test_expert_training_continues_a_finished_expert(tmp_path):
    """`init_from` loads a finished expert (no replay buffer beside it) and trains it on to `steps` in all: SAC
    collects its `learning_starts` steps afresh before updating; other settings or no more steps are refused."""
    import json

    from stable_baselines3 import SAC

    from xmorph.errors import XmorphError
    from xmorph.experts.trained import train_expert

    kwargs = {"learning_starts": 50, "batch_size": 32, "buffer_size": 1000}
    first = tmp_path / "first"
    train_expert("swimmer", "sac", steps=100, out=first, episodes=1, checkpoint_every=0, **kwargs)
    with pytest.raises(XmorphError, match="seed"):
        train_expert("swimmer", "sac", steps=200, seed=1, out=tmp_path / "x", episodes=1,
                     init_from=first / "expert.zip", **kwargs)
    with pytest.raises(XmorphError, match="more"):
        train_expert("swimmer", "sac", steps=100, out=tmp_path / "x", episodes=1, init_from=first / "expert.zip",
                     **kwargs)
    info = train_expert("swimmer", "sac", steps=200, out=tmp_path / "more", episodes=1, checkpoint_every=0,
                        init_from=first / "expert.zip", **kwargs)
    model = SAC.load(tmp_path / "more" / "expert.zip", device="cpu")
    assert model.num_timesteps == 200 and model.learning_starts == 150
    assert info["init_from"] == str(first / "expert.zip") and "--init-from" in info["made_by"]
    assert json.loads((tmp_path / "more" / "expert.json").read_text())["steps"] == 200


def test_expert_on_normalised_observations_acts_on_raw_ones(tmp_path):
    """An expert trained through VecNormalize saves its statistics beside expert.zip (and in its checkpoint, so
    a resumed run keeps them); `load_expert_policy` applies them, so it acts on raw observations: its action is
    the model's on the normalised observation, not on the raw one. A missing statistics file is an error."""
    import numpy as np
    from stable_baselines3 import PPO

    from xmorph.errors import XmorphError
    from xmorph.experts.trained import OBS_NORMALIZATION, load_expert_policy, train_expert

    out = tmp_path / "expert"
    kwargs = {"n_steps": 64, "batch_size": 32}
    train_expert("swimmer", "ppo", steps=128, out=out, episodes=1, checkpoint_every=64,
                 normalize_observations=True, **kwargs)
    train_expert("swimmer", "ppo", steps=256, out=out, episodes=1, checkpoint_every=64,
                 normalize_observations=True, resume=True, **kwargs)
    with np.load(out / "training" / OBS_NORMALIZATION) as saved:
        assert float(saved["count"]) > 256  # the statistics went on from the checkpoint, not from scratch
    with np.load(out / OBS_NORMALIZATION) as saved:
        mean, std = saved["mean"], np.sqrt(saved["var"] + float(saved["epsilon"]))
    obs = np.random.default_rng(0).normal(size=8) * 3.0
    model = PPO.load(out / "expert.zip", device="cpu")
    expected = model.predict(np.clip((obs - mean) / std, -10, 10), deterministic=True)[0]
    np.testing.assert_allclose(load_expert_policy(out / "expert.zip")(obs), expected, rtol=1e-6)
    assert not np.allclose(model.predict(obs, deterministic=True)[0], expected)
    (out / OBS_NORMALIZATION).unlink()
    with pytest.raises(XmorphError, match="normalised observations"):
        load_expert_policy(out / "expert.zip")


def test_dense_ppo_killed_and_resumed_ends_as_one_never_interrupted(tmp_path, monkeypatch):
    """The shared on-policy loop (`xmorph.rl.algorithm`), through the dense-reward baseline: a run killed in its
    third iteration and resumed from its checkpoint ends with the same weights as a run never interrupted."""
    import torch

    import xmorph.rl.algorithm
    from xmorph.baselines.dense_ppo import PPO

    cfg = dict(morphology="point", maze="umaze", iterations=3, steps_per_iteration=256, hidden=(16,), eval_every=2,
               eval_episodes=1, checkpoint_every=1, ppo={"kl_coef": 0.0, "epochs": 2, "minibatch_size": 128})
    PPO(cfg).learn(run_dir=tmp_path / "whole", progress=False)

    update, calls = xmorph.rl.algorithm.ppo_update, []

    def dies_in_the_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return update(*args, **kwargs)

    monkeypatch.setattr(xmorph.rl.algorithm, "ppo_update", dies_in_the_third)
    with pytest.raises(KeyboardInterrupt):
        PPO(cfg).learn(run_dir=tmp_path / "killed", progress=False)
    monkeypatch.setattr(xmorph.rl.algorithm, "ppo_update", update)
    PPO().learn(run_dir=tmp_path / "killed", resume=True, progress=False)

    whole, resumed = (torch.load(tmp_path / name / "checkpoints" / "latest.pt", weights_only=False)
                      for name in ("whole", "killed"))
    assert whole["iteration"] == resumed["iteration"] == 3
    for key, value in whole["actor_critic"].items():
        assert torch.equal(value, resumed["actor_critic"][key]), key

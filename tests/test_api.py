"""The public API in Stable-Baselines3's shape: learn / save / load / predict, SB3's evaluate_policy on an xmorph
model, and the command line training exactly what the Python API trains."""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import yaml

import xmorph
from xmorph import AIRL, BC, GAIL, SAIL, evaluate_policy, load_policy, make_maze_env

TINY = dict(num_demos=2, explore_steps=200, steps_per_iteration=128, predictor_epochs=1,
            inverse_pretrain_updates=5, pretrain_updates=5, eval_episodes=1, hidden=(16,))


def test_public_names_are_importable_and_documented():
    for name in xmorph.__all__:
        obj = getattr(xmorph, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert inspect.getdoc(obj), f"{name} has no docstring"
    for cls in (SAIL, GAIL, AIRL, BC):
        for method in ("learn", "save", "load", "predict"):
            assert inspect.getdoc(getattr(cls, method)), f"{cls.__name__}.{method}"


def test_learn_save_load_predict_and_stable_baselines3_evaluates_the_model(tmp_path):
    from stable_baselines3.common.evaluation import evaluate_policy as sb3_evaluate_policy

    model = SAIL(expert="point", imitator="point", maze="umaze", iterations=1, **TINY)
    assert model.learn(run_dir=tmp_path / "run", progress=False) is model
    env = make_maze_env("point", "umaze")
    obs, _ = env.reset(seed=0)
    action, state = model.predict(obs, deterministic=True)
    assert action.shape == (2,) and state is None
    path = model.save(tmp_path / "point.pt")
    for loaded in (SAIL.load(path), SAIL.load(tmp_path / "run")):
        np.testing.assert_allclose(loaded.predict(obs)[0], action, atol=1e-6)
        assert loaded.config == model.config
    np.testing.assert_allclose(load_policy(path)(obs), action, atol=1e-5)  # the file is a policy checkpoint too
    mean, std = sb3_evaluate_policy(SAIL.load(path), env, n_eval_episodes=2)
    assert np.isfinite(mean) and np.isfinite(std)
    assert evaluate_policy(model, env, episodes=2, progress=False).episodes == 2
    with pytest.raises(xmorph.XmorphError, match="no policy yet"):
        SAIL().predict(obs)


def test_the_command_line_trains_what_the_python_api_trains(cli, tmp_path):
    """`xmorph train` is a thin layer over SAIL(...): the same pair and fields give the same resolved config,
    preset included."""
    sets = [f"--set={k}={list(v) if isinstance(v, tuple) else v}" for k, v in TINY.items() if k != "num_demos"]
    code, out, err = cli("train", "--expert", "point", "--imitator", "ant", "--iterations", "0", "--num-demos", "2",
                         "--runs-dir", str(tmp_path), "--name", "cli", *sets)
    assert code == 0, err
    assert "preset cross_body" in out
    SAIL(expert="point", imitator="ant", maze="umaze", iterations=0, seed=0,
         **TINY).learn(run_dir=tmp_path / "api", progress=False)
    from_cli, from_api = (yaml.safe_load((tmp_path / name / "config.yaml").read_text()) for name in ("cli", "api"))
    assert from_cli == from_api
    assert from_api["preset"] == "cross_body" and from_api["predictor"] == "mlp"
    assert from_api["controller"].endswith("ant/controller.pt")  # 'auto' resolved to the shipped controller

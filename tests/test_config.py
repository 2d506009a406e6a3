"""Configs: one way to set a field everywhere, every name and type checked; presets as data."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from xmorph.config import ConfigError, list_presets, load_preset, parse_overrides
from xmorph.rl.ppo import PPOConfig
from xmorph.sail.algorithm import SAIL, SAILConfig, preset_for


def test_an_unknown_field_is_refused_with_a_did_you_mean():
    with pytest.raises(ConfigError, match="kl_coeff: not a field of SAILConfig; did you mean 'kl_coef'"):
        SAILConfig.from_dict({"kl_coeff": 0.1})
    with pytest.raises(ConfigError, match="ppo.lrr: not a field of PPOConfig; did you mean 'lr'"):
        SAILConfig.from_dict({"ppo": {"lrr": 0.1}})
    assert SAILConfig.from_dict({"kl_coeff": 0.1, "ppo": {"bogus": 1}}, strict=False) == SAILConfig()


@pytest.mark.parametrize("values, message", [
    ({"iterations": 1.5}, "iterations: must be an integer, got 1.5"),
    ({"use_kl": 1}, "use_kl: must be true or false, got 1"),
    ({"hidden": "wide"}, "hidden: must be a list of integers, got 'wide'"),
    ({"ppo": {"lr": "abc"}}, "ppo.lr: must be a number, got 'abc'"),
    ({"maze": 3}, "maze: must be a string or null, got 3"),
    ({"seed": None}, "seed: must be an integer, got null"),
    ({"ppo": 0.1}, "ppo: expected a mapping of fields"),
])
def test_a_wrong_type_names_the_field_and_the_type_expected(values, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        SAILConfig.from_dict(values)


@pytest.mark.parametrize("values, message", [
    ({"subgoal_cells": -1.0}, "subgoal_cells must be > 0, got -1.0"),
    ({"demo_noise": float("nan")}, "demo_noise must be >= 0, got nan"),
    ({"critic_hidden": [64, 0]}, "critic_hidden: each item must be >= 1, got [64, 0]"),
    ({"ppo": {"gamma": 1.5}}, "ppo.gamma must be in (0, 1], got 1.5"),
    ({"ppo": {"average_decay": 1.0}}, "ppo.average_decay must be in [0, 1), got 1.0"),
    ({"num_envs": 0}, "num_envs must be >= 1, got 0"),
])
def test_a_value_out_of_its_fields_range_is_refused_naming_the_range(values, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        SAILConfig.from_dict(values)


def test_every_configs_defaults_and_none_lie_in_their_fields_ranges():
    from xmorph.baselines.adversarial import AdversarialConfig
    from xmorph.baselines.bc import BCConfig
    from xmorph.baselines.dense_ppo import DensePPOConfig
    from xmorph.controller import ControllerConfig

    for config in (SAILConfig, AdversarialConfig, BCConfig, DensePPOConfig, ControllerConfig, PPOConfig):
        config()  # the defaults pass
    assert SAILConfig(subgoal_cells=None, reward_scale=None).subgoal_cells is None  # None is "not set"
    with pytest.raises(ConfigError, match=r"subgoal_min \(2.0\) must not exceed subgoal_max \(1.0\)"):
        ControllerConfig(subgoal_min=2.0)
    with pytest.raises(ConfigError, match="disc_lr must be > 0"):
        AdversarialConfig(disc_lr=0.0)
    with pytest.raises(ConfigError, match="updates must be >= 1"):
        BCConfig(updates=0)


def test_values_are_converted_as_the_field_wants_them():
    cfg = SAILConfig.from_dict({"hidden": [32, 32], "beta": 1, "demos": Path("/data/d"), "maze": None})
    assert cfg.hidden == (32, 32) and isinstance(cfg.beta, float) and cfg.demos == "/data/d" and cfg.maze is None
    assert SAILConfig.from_dict(cfg.to_dict()) == cfg  # to_dict round-trips (lists for tuples)


def test_a_partial_nested_mapping_sets_only_its_fields_over_the_methods_own_defaults():
    from xmorph.baselines.adversarial import AdversarialConfig

    gail = AdversarialConfig.from_dict({"ppo": {"target_kl": 0.02}})
    assert gail.ppo.kl_coef == 0.0 and gail.ppo.target_kl == 0.02  # GAIL's PPO has no prior
    assert SAILConfig().replace(ppo={"lr": 1e-4}).ppo == PPOConfig(lr=1e-4)


def test_overrides_parse_as_yaml_with_dotted_names():
    assert parse_overrides(["ppo.lr=1e-4", "hidden=[16, 16]", "maze=null", "use_kl=false", "name=x"]) == {
        "ppo": {"lr": 1e-4}, "hidden": [16, 16], "maze": None, "use_kl": False, "name": "x"}
    with pytest.raises(ConfigError, match="expected NAME=VALUE"):
        parse_overrides(["kl_coef"])


def test_presets_are_data_picked_from_the_pair_and_recorded():
    assert set(list_presets()) == {"cross_body", "mismatch_body", "none"}
    assert (preset_for("point", "ant", "umaze"), preset_for("ant", "heavy_ant", None),
            preset_for("point", "point", "umaze")) == ("cross_body", "mismatch_body", "none")
    for name in list_presets():  # every preset's fields are SAILConfig fields of the right types
        SAILConfig.from_dict(load_preset(name))
    model = SAIL(expert="ant", imitator="heavy_ant", maze=None, demos="d", sigma=0.2)
    assert model.config.preset == "mismatch_body" and model.config.sigma == 0.2 and model.config.kl_coef == 0.1
    assert SAIL(expert="ant", imitator="heavy_ant", maze=None, demos="d", preset="none").config.kl_coef == 1.0
    with pytest.raises(ConfigError, match="unknown preset 'fast'"):
        SAIL(preset="fast")


def test_a_variant_steered_by_a_controller_is_kept_closer_to_its_prior():
    """kl_coef None: 3.0 for a variant of another body with a controller, 1.0 for a body of its own kind; a value
    given is kept, and use_kl False drops the term whatever it is."""
    def kl(imitator: str, **fields) -> tuple[float, float]:
        config = SAIL(expert="point", imitator=imitator, maze="umaze", **fields).config
        return config.kl_coef, config.ppo.kl_coef

    assert kl("heavy_ant") == (3.0, 3.0)  # recorded resolved, so a resumed run keeps it
    assert kl("ant") == (1.0, 1.0) and kl("rover") == (1.0, 1.0)
    assert kl("heavy_ant", kl_coef=1.0) == (1.0, 1.0)
    assert kl("heavy_ant", use_kl=False) == (3.0, 0.0)

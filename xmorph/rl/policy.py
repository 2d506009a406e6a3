"""Policies as xmorph runs and evaluates them: ``policy(obs_dict) -> action``.

A policy is anything callable on a MazeEnv observation dict (the scripted expert, a random policy, a trained
network). Trained policies are saved as a checkpoint entry ``{"class": "module:Class", "kwargs": {...},
"state_dict": {...}}`` so that `load_policy` can rebuild them from a run folder or a ``.pt`` file without
knowing in advance which algorithm made them.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from xmorph.errors import XmorphError
from xmorph.experts import make_expert
from xmorph.goals import GOAL_INPUTS
from xmorph.morphology import import_object
from xmorph.rl.nets import Normalizer, mlp, numpy_mlp, numpy_normalizer
from xmorph.runs import latest_checkpoint


class Policy(Protocol):
    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray: ...


class RandomPolicy:
    """Uniform random actions (a baseline and a smoke test)."""

    def __init__(self, action_space: gym.spaces.Box, seed: int | None = None):
        self.space = action_space
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return self.rng.uniform(self.space.low, self.space.high).astype(np.float64)


class GaussianMLPPolicy(nn.Module):
    """A diagonal-Gaussian MLP policy on flattened observations (`inputs`); `Actor` runs it.

    Inputs are normalised by statistics fit once and saved with the weights; the log standard deviation is a
    state-independent parameter. `action_gain` scales the network's mean, so that a controller trained at gain 1
    can be shipped to act more gently (`xmorph controller evaluate --walks --gain`; docs/why-defaults.md)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (256, 256), cell_size: float = 1.0,
                 init_log_std: float = -0.5, activation: str = "tanh", goal_input: str = "absolute",
                 action_gain: float = 1.0):
        super().__init__()
        self.kwargs = {"obs_dim": obs_dim, "act_dim": act_dim, "hidden": tuple(hidden), "cell_size": cell_size,
                       "init_log_std": init_log_std, "activation": activation, "goal_input": goal_input,
                       "action_gain": action_gain}
        self.action_gain = action_gain
        self.inputs = GOAL_INPUTS[goal_input]
        act = {"tanh": nn.Tanh, "relu": nn.ReLU}[activation]
        self.normalizer = Normalizer(obs_dim)
        self.mean = mlp(obs_dim, act_dim, hidden, act)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(init_log_std)))
        self.cell_size = cell_size

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.from_prepared(self.prepare(x))

    def prepare(self, x: torch.Tensor) -> torch.Tensor:
        """What the trained weights act on: the normalised inputs. PPO prepares its batch once (`ppo_update`)."""
        return self.normalizer(x)

    def from_prepared(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mean, log_std) from `prepare`'s output."""
        return self.action_gain * self.mean(z), self.log_std.expand(z.shape[:-1] + self.log_std.shape)

    def with_gain(self, gain: float) -> GaussianMLPPolicy:
        """This policy (the same weights, shared) acting at `gain`."""
        self.action_gain = self.kwargs["action_gain"] = float(gain)
        return self

    def numpy_mean(self) -> Callable[[np.ndarray], np.ndarray]:
        """A frozen numpy copy of the mean network, for per-step acting (a third of torch's batch-1 cost), with
        the input normaliser and the action gain folded into its first and last layers."""

        gain = np.full(self.kwargs["act_dim"], float(self.action_gain))
        return numpy_mlp(self.mean, inputs=numpy_normalizer(self.normalizer), output=(gain, np.zeros_like(gain)))

    def frozen_act(self):
        """`act` on a frozen numpy copy of the current weights, for evaluating many steps quickly."""
        mean_of, inputs, cell = self.numpy_mean(), self.inputs, self.cell_size
        return lambda obs: np.clip(mean_of(inputs(obs, cell)), -1.0, 1.0)


class Actor:
    """A trained policy network as it acts: ``actor(obs) -> action`` for one observation (a frozen numpy copy
    of the weights: a third of torch's cost at batch 1), and `predict` for one observation or a batch, in
    Stable-Baselines3's signature, so that SB3's `evaluate_policy` runs xmorph policies."""

    def __init__(self, module: nn.Module):
        self.module = module
        self._act = None

    def __call__(self, obs: Any) -> np.ndarray:
        if self._act is None:  # the numpy copy is made once, on the first step
            self._act = self.module.frozen_act()
        return self._act(obs)

    def check_fits(self, env: gym.Env, body: str, trained_for: str | None = None) -> None:
        """Refuse an env whose observations this policy cannot read (another body's), naming the body the
        policy was trained for when it is known."""
        obs, _ = env.reset(seed=0)
        width = np.shape(self.module.inputs(obs, self.module.cell_size))[-1]
        wants = self.module.kwargs["obs_dim"]
        if width != wants:
            was = f" it was trained for {trained_for!r}" if trained_for else ""
            raise XmorphError(f"the policy reads {wants} inputs, the {body!r} body gives {width}:{was}; pass "
                              f"--morphology {trained_for or 'BODY'}")

    @torch.no_grad()
    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The mean action (`deterministic`) or a sample of the policy, clipped to [-1, 1]; `state` is
        returned as given (xmorph's policies have no recurrent state)."""
        x = torch.as_tensor(self.module.inputs(observation, self.module.cell_size), dtype=torch.float32)
        mean, log_std = self.module(x)
        action = mean if deterministic else mean + log_std.exp() * torch.randn_like(mean)
        return np.clip(action.numpy().astype(np.float64), -1.0, 1.0), state


# --------------------------------------------------------------------------------------------------------------
# Checkpoint entries
# --------------------------------------------------------------------------------------------------------------


def policy_entry(policy: nn.Module) -> dict[str, Any]:
    """The checkpoint entry that `load_policy` rebuilds `policy` from."""
    cls = type(policy)
    return {"class": f"{cls.__module__}:{cls.__qualname__}", "kwargs": dict(policy.kwargs),
            "state_dict": policy.state_dict()}


MOVED = {"xmorph.policy:GaussianMLPPolicy": "xmorph.rl.policy:GaussianMLPPolicy"}
"""Policy classes that moved, by the name older checkpoints (the shipped controllers among them) record."""


def policy_from_entry(entry: dict[str, Any]) -> nn.Module:
    cls = import_object(MOVED.get(entry["class"], entry["class"]), "policy checkpoint")
    policy = cls(**entry["kwargs"])
    policy.load_state_dict(entry["state_dict"])
    policy.eval()
    return policy


def save_policy(policy: nn.Module, path: str | os.PathLike, config: Mapping[str, Any] | None = None) -> Path:
    """The policy alone, small, in a file `load_policy` reads; `config` (the run's) tells `xmorph evaluate`
    the body and the maze it was trained for."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save({"policy": policy_entry(policy), **({"config": dict(config)} if config else {})}, tmp)
    os.replace(tmp, path)  # never leave a half-written checkpoint behind
    return path


def load_policy(spec: str | os.PathLike, env: gym.Env | None = None, seed: int | None = None) -> Policy:
    """A policy from ``expert:NAME``, ``random``, a checkpoint file, or a run folder (its latest checkpoint)."""
    text = str(spec)
    if text.startswith("expert:"):
        if env is None:
            raise XmorphError("an expert policy needs the env it acts in")
        return make_expert(text.split(":", 1)[1], env, seed=seed)
    if text == "random":
        if env is None:
            raise XmorphError("a random policy needs the env it acts in")
        return RandomPolicy(env.action_space, seed=seed)
    path = Path(text)
    if path.is_dir():
        ckpt = latest_checkpoint(path)
        if ckpt is None:
            raise XmorphError(f"run folder {path} has no checkpoint (looked in {path / 'checkpoints'})")
        path = ckpt
    if not path.is_file():
        raise XmorphError(f"no policy {text!r}: not 'expert:NAME', 'random', a checkpoint file or a run folder")
    return Actor(load_policy_module(path))


def saved_config(spec: str | os.PathLike) -> dict[str, Any]:
    """The config saved with a model or policy file (`Algorithm.save`, `save_policy`), or {} for anything else."""
    path = Path(spec)
    if not path.is_file():
        return {}
    try:
        blob = torch.load(path, map_location="cpu", weights_only=False)
    except Exception:  # not a checkpoint: load_policy says so
        return {}
    return dict(blob.get("config") or {}) if isinstance(blob, dict) else {}


def load_policy_module(path: str | os.PathLike) -> nn.Module:
    """The policy network stored in a checkpoint file (its 'policy' entry)."""
    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:
        raise XmorphError(f"{path}: not a readable checkpoint ({exc})") from None
    if not isinstance(blob, dict) or "policy" not in blob:
        raise XmorphError(f"{path}: checkpoint has no 'policy' entry")
    return policy_from_entry(blob["policy"])

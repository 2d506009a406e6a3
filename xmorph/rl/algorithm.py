"""The model every xmorph method is, in Stable-Baselines3's shape, and the on-policy loop they share.

    model = SAIL(expert="point", imitator="ant", maze="umaze")
    model.learn(200_000)                       # env steps, into a run folder: config, metrics, checkpoints
    model.save("ant.pt")
    action, _ = SAIL.load("ant.pt").predict(obs, deterministic=True)

`Algorithm` holds a config and the deployed policy: `predict`, `save`, `load`, `evaluate`. `OnPolicyAlgorithm`
owns the loop of every method trained by PPO (SAIL, GAIL, AIRL, the controller, PPO on a dense reward):
seeding, collection, the PPO update with its optional KL prior, the evaluation schedule, checkpoints, resume and
logging. A method supplies what differs through a few hooks:

    _setup()                    build the task, demonstrations and networks (sets ac, deployed, optimizer)
    _pretrain_stages()          a fresh run's start as named steps, each checkpointed (SAIL: f, g, the policy)
    pretrain_attributes         attributes a pre-training checkpoint keeps besides the parts (e.g. data)
    _init_metrics()             what to log at step 0 (the "init" score), or None
    _rewards(rollout, gen)      the rewards PPO maximises, and metrics (SAIL: the Wasserstein critic)
    _between(rollout, rng)      work after the rewards and before PPO (SAIL: refit g)
    _prior(rollout)             (mean, std) of the action prior at the rollout's states, or None
    evaluate(policy)            the task's own score of a policy
    _parts(), _counters()       what a checkpoint holds besides the actor-critic and its optimizer

Every iteration draws its randomness from (seed, iteration) alone and the whole state is checkpointed, so a run
killed and resumed ends as one never interrupted.
"""

from __future__ import annotations

import contextlib
import os
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from xmorph.config import Config, ConfigError
from xmorph.errors import XmorphError
from xmorph.rl.policy import Actor, policy_entry, policy_from_entry
from xmorph.rl.ppo import ActorCritic, PolicyAverage, PPOConfig, ppo_update, progress_remaining
from xmorph.rl.rollout import Rollout, collect, ppo_batch
from xmorph.runs import Run, Stateful, default_run_name

class TrainingDiverged(RuntimeError):
    """A loss or a reward turned NaN or infinite: training stopped there (exit 1, not a result)."""


Callback = Callable[["OnPolicyAlgorithm", dict[str, Any]], Any]
"""Called after every iteration with the model and the iteration's logged metrics; returning False stops."""


@dataclass
class OnPolicyConfig(Config):
    """The fields the on-policy loop reads; each method's config adds its own."""

    seed: int = 0
    """Seeds everything: networks, exploration, every iteration's collection and minibatches."""
    iterations: int = 100
    """PPO iterations of `steps_per_iteration` env steps each (`learn(total_env_steps)` sets it)."""
    steps_per_iteration: int = 2048
    """Env steps collected per iteration, all used by one PPO update."""
    num_envs: int = 1
    """Envs collecting an iteration at once, each a block of steps_per_iteration / num_envs steps from a fresh
    episode, in parallel threads (their physics overlaps); 1 is the plain loop. A block shorter than the time
    limit cuts every episode, and is warned of."""
    value_warmup: int = 0
    """Iterations at the start in which only the value network learns."""
    hidden: tuple[int, ...] = (256, 256, 256)
    """Widths of the policy's and the value network's hidden layers."""
    value_hidden: tuple[int, ...] | None = None
    """Widths of the value network's hidden layers, if not `hidden`'s."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """PPO's settings, the KL prior's weight among them."""
    eval_every: int = 10
    """Evaluate the deployed policy every this many iterations (and after the last)."""
    eval_episodes: int = 20
    """Episodes per evaluation."""
    checkpoint_every: int = 10
    """Checkpoint every this many iterations (and after the last)."""
    min_log_std: float | None = None
    """Floor of the policy's log-std after each update (keeps PPO exploring); None: no floor."""
    torch_threads: int | None = 1
    """Torch's CPU threads (None or 0: torch's choice, one per core). One by default: a second thread pays only
    on an otherwise idle machine, costs much beside a busy process, and changes a run's numbers
    (docs/why-defaults.md)."""

    bounds = {"seed": ">= 0", "iterations": ">= 0", "steps_per_iteration": ">= 1", "num_envs": ">= 1",
              "value_warmup": ">= 0", "hidden": ">= 1", "value_hidden": ">= 1", "eval_every": ">= 1",
              "eval_episodes": ">= 1", "checkpoint_every": ">= 1", "torch_threads": ">= 0"}  # iterations 0: the init


class Algorithm:
    """A config and a deployed policy: `predict` / `save` / `load` / `evaluate`, as Stable-Baselines3's models.

    Subclasses set `config_class` and `name`, and build the deployed policy in `learn`."""

    config_class: ClassVar[type[Config]]
    name: ClassVar[str]

    def __init__(self, config: Config | Mapping[str, Any] | None = None, **overrides: Any):
        self.config = self._make_config(config, overrides)
        self.run: Run | None = None
        self._policy: torch.nn.Module | None = None
        self._actor: Actor | None = None

    @classmethod
    def _make_config(cls, config: Config | Mapping[str, Any] | None, overrides: Mapping[str, Any]) -> Config:
        """The config from a config object or mapping and keyword overrides, every name and type checked."""
        if isinstance(config, cls.config_class):
            return config.replace(**overrides) if overrides else config
        if config is not None and not isinstance(config, Mapping):
            raise ConfigError(f"{cls.__name__}: config must be a {cls.config_class.__name__} or a mapping, "
                              f"got {type(config).__name__}")
        return cls.config_class.from_dict({**(config or {}), **overrides})

    def config_record(self) -> dict[str, Any]:
        """What a run folder's config.yaml holds: the method's name and the resolved config."""
        return {"method": self.name, **self.config.to_dict()}

    def _open_run(self, run_dir: str | os.PathLike) -> Run:
        """Reopen `run_dir` to resume it: its config replaces this model's; a run of another method is refused."""
        run = Run(run_dir, resume=True)
        if run.config.get("method", self.name) != self.name:
            raise XmorphError(f"{run_dir} holds a {run.config['method']} run, not a {self.name} run")
        self.config = self.config_class.from_dict(run.config, strict=False)
        return run

    # ---- acting --------------------------------------------------------------------------------------------
    @property
    def policy(self) -> torch.nn.Module:
        """The deployed policy network (after `learn` or `load`)."""
        if self._policy is None:
            raise XmorphError(f"{type(self).__name__} has no policy yet: call learn() or load() first")
        return self._policy

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The policy's action for one observation or a batch (Stable-Baselines3's `predict`, so its
        `evaluate_policy` runs an xmorph model): the mean action if `deterministic`, else a sample."""
        return self.actor().predict(observation, state, episode_start, deterministic)

    def actor(self) -> Actor:
        """The deployed policy as ``actor(obs) -> action`` on frozen weights (fast per-step acting)."""
        if self._actor is None or self._actor.module is not self.policy:
            self._actor = Actor(self.policy)
        return self._actor

    # ---- files ---------------------------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the config and the deployed policy to `path` (a ``.pt`` file `load` and `load_policy` read)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        cls = type(self)
        blob = {"algorithm": f"{cls.__module__}:{cls.__qualname__}", "config": self.config.to_dict(),
                "policy": policy_entry(self.policy)}
        tmp = path.with_name(f".{path.name}.tmp")
        torch.save(blob, tmp)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike):
        """A model from a file written by `save`, or from a run folder (its config and latest checkpoint)."""
        path = Path(path)
        if path.is_dir():
            run = Run(path, resume=True, tensorboard=False)
            checkpoint = run.load_checkpoint()
            if checkpoint is None:
                raise XmorphError(f"run folder {path} has no checkpoint")
            config, entry = run.config, checkpoint["policy"]
        else:
            try:
                blob = torch.load(path, map_location="cpu", weights_only=False)
            except (OSError, RuntimeError, EOFError, ValueError) as exc:
                raise XmorphError(f"{path}: not a readable model file ({exc})") from None
            if not isinstance(blob, dict) or "config" not in blob or "policy" not in blob:
                raise XmorphError(f"{path}: not a model saved by {cls.__name__}.save")
            config, entry = blob["config"], blob["policy"]
        model = cls(cls.config_class.from_dict(config, strict=False))
        model._policy = policy_from_entry(entry)
        return model


class OnPolicyAlgorithm(Algorithm):
    """PPO's loop with a method's reward and prior (see the module's docstring for the hooks)."""

    config_class: ClassVar[type[OnPolicyConfig]] = OnPolicyConfig
    label: ClassVar[str] = "PPO"
    """The progress bar's name."""
    postfix: ClassVar[str] = "success_rate"
    """The evaluation metric the progress bar shows."""
    pretrain_attributes: ClassVar[tuple[str, ...]] = ()
    """Attributes that pre-training makes and a pre-training checkpoint keeps besides the parts."""

    ac: ActorCritic
    optimizer: torch.optim.Optimizer
    deployed: PolicyAverage

    def __init__(self, config: Config | Mapping[str, Any] | None = None, **overrides: Any):
        super().__init__(config, **overrides)
        self.iteration = 0
        self.env_steps = 0
        self.timings: dict[str, float] = {}
        self._built = False
        self._collect_envs: list | None = None

    # ---- hooks (see the module docstring) ------------------------------------------------------------------
    def _setup(self) -> None:
        raise NotImplementedError

    def _pretrain_stages(self) -> list[tuple[str, Callable[[], None]]]:
        """A fresh run's start, before the first iteration, as (name, step) pairs. Each step is checkpointed
        when it ends (with torch's global generator), so a run killed in pre-training resumes at the step it
        was in and goes on as it would have; a step's own generators must be made from the seed."""
        return []

    def _init_metrics(self) -> dict[str, Any] | None:
        return None

    def _rewards(self, rollout: Rollout, gen: torch.Generator) -> tuple[np.ndarray, dict[str, float]]:
        """The env's own reward (plain PPO)."""
        return rollout.rewards, {}

    def _between(self, rollout: Rollout, rng: np.random.Generator) -> dict[str, float]:
        return {}

    def _prior(self, rollout: Rollout) -> tuple[torch.Tensor, torch.Tensor] | None:
        return None

    def _collect(self, rng: np.random.Generator) -> Rollout:
        """`steps_per_iteration` steps of the stochastic policy, starting from fresh, seeded episodes."""
        return collect(self.collect_envs, self.ac.policy, self.config.steps_per_iteration, rng, self.inputs)

    @property
    def collect_envs(self) -> list:
        """`num_envs` envs to collect in: `self.env` and copies made by `_make_env`, once."""
        if self._collect_envs is None:
            self._collect_envs = [self.env] + [self._make_env() for _ in range(self.config.num_envs - 1)]
            block = self.config.steps_per_iteration // self.config.num_envs
            limit = getattr(self.env.spec, "max_episode_steps", None)
            if limit and block < limit:  # legitimate in a smoke test, a silent loss in a real run
                warnings.warn(f"{block} steps per env and iteration (steps_per_iteration / num_envs) is under the "
                              f"episode's time limit of {limit}: every episode is cut at {block} steps, so "
                              f"what happens later in one (a goal reached late) is never collected; use fewer "
                              f"envs or more steps per iteration", stacklevel=2)
        return self._collect_envs

    def _make_env(self):
        """Another env like `self.env` (for `num_envs`): by default made again from its Gymnasium spec."""
        return gym.make(self.env.spec)

    def _rollout_metrics(self, rollout: Rollout) -> dict[str, float]:
        return {}

    def _parts(self) -> dict[str, Stateful]:
        return {}

    def _counters(self) -> dict[str, Any]:
        """Plain values a checkpoint keeps besides the iteration and the env steps."""
        return {}

    def _load_counters(self, state: Mapping[str, Any]) -> None:
        pass

    def evaluate(self, policy: torch.nn.Module | None = None, episodes: int | None = None) -> dict[str, Any]:
        """`episodes` (default `eval_episodes`) episodes of `policy`'s mean action on the task; by default of
        the deployed policy."""
        policy = self.deployed.policy if policy is None else policy
        return self.task.evaluate(policy.frozen_act(), episodes or self.config.eval_episodes)

    def _close(self) -> None:
        task = getattr(self, "task", None)
        if task is not None:
            task.close()

    # ---- learn ---------------------------------------------------------------------------------------------
    def learn(self, total_env_steps: int | None = None, *, run_dir: str | os.PathLike | None = None,
              resume: bool = False, progress: bool = True, callback: Callback | None = None):
        """Train for `total_env_steps` env steps (default: the config's `iterations`) into `run_dir` (default
        ``runs/<method>-...-<time>``); `resume` continues the run checkpointed there, with its own config.
        Called again on a trained model, it trains on in the same run folder up to the new budget."""
        if total_env_steps is not None:
            if total_env_steps < 1:
                raise ConfigError(f"total_env_steps must be at least 1, got {total_env_steps}")
            self.config = self.config.replace(iterations=max(1, total_env_steps // self.config.steps_per_iteration))
        if self._built and run_dir is None and not resume:  # train on: a larger budget in the same run
            self.run = Run(self.run.path, resume=True)
            self.run.lock()
            self.run.update_config(self.config_record())
            go_on = True
        else:
            self.build(run_dir, resume)
            go_on = False
        try:
            self._train(resume, progress, callback, go_on)
        finally:
            self.run.close()
            self._close()
        self._policy = self.deployed.policy
        self._actor = None  # its frozen copy would hold the weights before this training
        return self

    def build(self, run_dir: str | os.PathLike | None = None, resume: bool = False) -> None:
        """Open the run folder (a new one, or `run_dir` to resume) and build the task, data and networks."""
        if resume:
            if run_dir is None:
                raise XmorphError("resume needs the run folder to continue (run_dir)")
            self.run = self._open_run(run_dir)
        else:
            self._check_inputs()
            self.run = Run(run_dir or Path("runs") / default_run_name(*self.run_name_parts()), self.config_record())
        self.run.lock()
        if self.config.torch_threads:
            torch.set_num_threads(self.config.torch_threads)
        torch.manual_seed(self.config.seed)
        try:
            self._setup()
        except BaseException:
            if not resume:
                self.run.discard()  # refused or stopped at start-up: no empty run folder left behind
            raise
        self._built = True
        if not resume:
            self.run.update_config(self.config_record())  # with what _setup resolved from the data

    def _check_inputs(self) -> None:
        """Refuse what cannot train before a run folder is made for it."""

    def run_name_parts(self) -> list[str]:
        return [self.name]

    def _train(self, resume: bool, progress: bool, callback: Callback | None, go_on: bool = False) -> None:
        cfg = self.config
        if go_on:
            self._load()  # from the folder's latest checkpoint, which another process may have moved on
        elif resume and self._load():
            tqdm.write(f"resumed {self.run.path} at iteration {self.iteration}")
        else:
            if resume:  # killed before its first checkpoint: go on from its pre-training, without its rows
                self.run.truncate_metrics(-1)
            done = self._load_pretrain() if resume else 0
            stages = self._pretrain_stages()
            steps = tqdm(total=len(stages), initial=done, desc=f"{self.label} pre-training", unit="step",
                         disable=not progress or not stages, leave=False)
            for k, (name, stage) in enumerate(stages[done:], start=done):
                steps.set_postfix_str(name)  # which step is running: a step may take a minute
                with self._timed(f"pretrain_{name}"):
                    stage()
                self._save_pretrain(k + 1)
                steps.update()
            steps.close()
            self.deployed.restart(self.ac.policy)
            init = self._init_metrics()
            if init is not None:
                self.run.log(0, env_steps=0, **init)
                self._save()
        bar = tqdm(total=cfg.iterations, initial=self.iteration, desc=self.label, unit="it", disable=not progress)
        evaluated = "-"  # the bar shows the last evaluation's score until the next one
        while self.iteration < cfg.iterations:
            self.iteration += 1
            began = time.perf_counter()
            rng, gen = self._iteration_rngs()
            with self._timed("collect"):
                rollout = self._collect(rng)
            # the part of "collect" spent inside env.step and reset: the rest is the overhead of acting
            self.timings["collect_in_env"] = self.timings.get("collect_in_env", 0.0) + rollout.env_seconds
            rewards, metrics = self._rewards(rollout, gen)
            metrics.update(self._between(rollout, rng))
            with self._timed("ppo"):
                metrics.update(self._update_policy(rollout, rewards, gen))
            if cfg.min_log_std is not None:  # a floor on the std keeps PPO exploring
                with torch.no_grad():
                    self.ac.policy.log_std.clamp_(min=cfg.min_log_std)
            self.deployed.update(self.ac.policy)
            self.env_steps += len(rollout.actions)
            metrics = {"env_steps": self.env_steps, "reward_mean": float(np.mean(rewards)),
                       "env_reward_mean": float(np.mean(rollout.rewards)),
                       "train_success_rate": float(np.mean(rollout.successes)) if rollout.successes else 0.0,
                       **metrics, **self._rollout_metrics(rollout),
                       "iteration_seconds": time.perf_counter() - began}
            if self.iteration % cfg.eval_every == 0 or self.iteration == cfg.iterations:
                metrics.update({f"eval/{k}": v for k, v in self.evaluate().items() if v is not None})
            if self.iteration == cfg.iterations and self.deployed.averaging:  # what the average is worth
                metrics.update({f"eval_last_policy/{k}": v for k, v in self.evaluate(self.ac.policy).items()
                                if v is not None})
            self._check_finite(rewards, metrics)
            self.run.log(self.iteration, **metrics)
            if self.iteration % cfg.checkpoint_every == 0 or self.iteration == cfg.iterations:
                self._save()
            bar.update(1)
            evaluated = metrics.get(f"eval/{self.postfix}", evaluated)
            bar.set_postfix({self.postfix: evaluated,
                             "reward": f"{metrics['reward_mean']:.3f}"})
            if callback is not None and callback(self, {"step": self.iteration, **metrics}) is False:
                break
        bar.close()

    def _check_finite(self, rewards: np.ndarray, metrics: Mapping[str, Any]) -> None:
        """Stop at the first iteration whose rewards or losses are NaN or infinite, instead of training on."""
        bad = None if np.isfinite(rewards).all() else "reward"
        bad = bad or next((k for k, v in metrics.items() if isinstance(v, float) and not np.isfinite(v)), None)
        if bad is not None:
            steps = sorted((self.run.path / "checkpoints").glob("step_*.pt"))  # zero-padded: sorted by step
            last = steps[-1] if steps else None
            raise TrainingDiverged(f"{self.label} iteration {self.iteration}: {bad} is not finite; the last good "
                                   f"checkpoint is {last or 'none'}")

    def _update_policy(self, rollout: Rollout, rewards: np.ndarray, gen: torch.Generator) -> dict[str, float]:
        prior = self._prior(rollout)
        batch = ppo_batch(self.ac, rollout, rewards, self.config.ppo, *(prior or ()))
        return ppo_update(self.ac, self.optimizer, batch, self.config.ppo, gen,
                          update_policy=self.iteration > self.config.value_warmup,
                          progress=progress_remaining(self.iteration, self.config.iterations))

    def _iteration_rngs(self) -> tuple[np.random.Generator, torch.Generator]:
        """This iteration's randomness, from (seed, iteration) alone, so that a resumed run draws the same."""
        seed = [self.config.seed, 2, self.iteration]
        return np.random.default_rng(seed), torch.Generator().manual_seed(
            int(np.random.SeedSequence(seed).generate_state(1)[0]))

    @contextlib.contextmanager
    def _timed(self, name: str):
        start = time.perf_counter()
        yield
        self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - start

    # ---- checkpoints ---------------------------------------------------------------------------------------
    def _all_parts(self) -> dict[str, Stateful]:
        return {"actor_critic": self.ac, "optimizer": self.optimizer, **self._parts(),
                **({"policy_average": self.deployed} if self.deployed.averaging else {})}

    def _save(self) -> Path:
        return self.run.save_training_state(self.iteration, self._all_parts(),
                                            policy=policy_entry(self.deployed.policy), iteration=self.iteration,
                                            env_steps=self.env_steps, timings=self.timings, **self._counters())

    def _save_pretrain(self, stages_done: int) -> None:
        kept = {name: getattr(self, name, None) for name in self.pretrain_attributes}
        self.run.save_pretrain_state(self._all_parts(), stages_done=stages_done, timings=self.timings,
                                     torch_rng=torch.get_rng_state(), **self._counters(), **kept)

    def _load_pretrain(self) -> int:
        """Restore the last pre-training checkpoint; the number of stages it had done (0 without one)."""
        state = self.run.load_pretrain_state(self._all_parts())
        if state is None:
            return 0
        self.timings = dict(state["timings"])
        torch.set_rng_state(state["torch_rng"])  # where an uninterrupted run's next step would find it
        self._load_counters(state)
        for name in self.pretrain_attributes:
            setattr(self, name, state[name])
        tqdm.write(f"resumed {self.run.path} in pre-training, after {state['stages_done']} of its steps")
        return state["stages_done"]

    def _load(self) -> bool:
        state = self.run.load_training_state(self._all_parts())
        if state is None:
            return False
        self.iteration, self.env_steps = state["iteration"], state["env_steps"]
        self.timings = dict(state.get("timings", {}))
        self._load_counters(state)
        return True


def fit_inputs_on_random_policy(env, ac: ActorCritic, inputs_of: Callable[[Any], np.ndarray], seed: int) -> None:
    """Normalise the policy's inputs with the statistics of a short run of the untrained policy (2048 steps)."""
    probe = collect(env, ac.policy, 2048, np.random.default_rng([seed, 9]), inputs_of)
    ac.policy.normalizer.fit(probe.obs)

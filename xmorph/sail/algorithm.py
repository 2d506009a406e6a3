"""SAIL: Algorithm 1 of the paper, as an `OnPolicyAlgorithm`.

    pre-train the state predictor f    (expert state sequences)
    pre-train the inverse dynamics g   (exploration transitions; plus demonstrations if the body is the same)
                                       -> action prior N(g(s, f(s)), sigma^2)
    pre-train the policy on the prior  (mean and log-std)        -> "init"
    for each iteration:                                          (the shared loop, `xmorph.rl.algorithm`)
        collect 2048 steps with the stochastic policy
        train the Wasserstein critic on expert vs imitator states, relabel the rewards
        update g from a replay of the imitator's transitions
        PPO update with the KL prior (policy frozen while the value net warms up)

Presets (``xmorph/assets/presets``) hold the settings of a kind of pair: `cross_body` (another body with a
goal-conditioned controller, in a maze), `mismatch_body` (another body's dynamics on a standard task), `none`
(the paper's settings). ``SAIL(expert=..., imitator=..., maze=...)`` picks one from the pair unless `preset`
names one; the run's resolved config records which, and every value it set.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from tqdm.auto import tqdm

from xmorph.baselines.bc import BCConfig, behavioural_cloning
from xmorph.config import ConfigError, load_preset, merge
from xmorph.controller import (ControllerConfig, GoalController, adaptation_config, calibrate_gain,
                               shipped_controller)
from xmorph.demos import Trajectory
from xmorph.errors import XmorphError
from xmorph.maze import Maze, get_maze
from xmorph.morphology import get_morphology
from xmorph.rl.algorithm import OnPolicyAlgorithm, OnPolicyConfig
from xmorph.rl.nets import adam, as_tensor
from xmorph.rl.policy import load_policy_module, save_policy
from xmorph.rl.ppo import ActorCritic, PolicyAverage, PPOConfig
from xmorph.rl.rollout import Rollout, absorb_failures, collect
from xmorph.runs import Stateful, latest_checkpoint
from xmorph.sail.critic import WassersteinCritic
from xmorph.sail.inverse import GoalControllerInverse, InverseDynamics, transitions
from xmorph.sail.prior import ActionPrior
from xmorph.sail.spaces import StateSpace
from xmorph.sail.subgoal_policy import SubgoalPolicy
from xmorph.sail.vae import StatePredictor
from xmorph.tasks import ImitationSetup, make_task


@dataclass
class SAILConfig(OnPolicyConfig, ImitationSetup):
    """Every knob of a SAIL run; the resolved config is written to the run folder. Why the defaults are what
    they are, with the measurements: docs/why-defaults.md."""

    preset: str = "none"
    """The preset whose values this config starts from (`SAIL` picks one from the pair; see the module)."""
    state_space: str = "auto"
    """'full' (the whole body state, same body only), 'goal' (x, y in cells), or 'auto' (full if same body)."""

    # State predictor f (Section 4.2)
    predictor: str = "vae"
    """'vae' (the paper) or 'mlp' (the ablation 'None' of Table 3)."""
    beta: float = 0.05
    """Weight of the VAE's KL term."""
    lookahead: int = 1
    """Predict k control steps ahead; 1 is the paper's next state. k > 1 is for another body's controller."""
    subgoal_cells: float | None = None
    """If set, the lookahead is chosen so that the expert moves this far (cells) in k steps on average."""
    min_subgoal_cells: float = 0.0
    """Across bodies: subgoals closer than this (cells) are pushed out to it (`xmorph.goals.aim_through`)."""
    final_approach_cells: float = 0.0
    """Within this many cells of the goal, the subgoal is the goal itself (goal space, goal-conditioned f)."""
    residual: bool = True
    """f predicts s_t+k - s_t instead of s_t+k."""
    goal_conditioned: bool | None = None
    """Condition f on the task's goal; None: yes in the goal space, no in the full state space."""
    predictor_epochs: int = 100
    """Epochs of f's training on the expert's states."""

    # Inverse dynamics g
    controller: str | None = None
    """The imitator's goal-conditioned controller (a checkpoint) as g across bodies; 'auto': the one shipped
    with the imitator, else one trained first (`controller_steps`). None: a fresh `InverseDynamics`."""
    controller_steps: int = 2_000_000
    """Env steps to train a controller from scratch when `controller` is 'auto' and none is shipped."""
    controller_adapt_steps: int = 1_000_000
    """Env steps to adapt the base body's controller to a variant of it (same joints and actuators) when
    `controller` is 'auto' and none is shipped with the variant; 0 trains one from scratch instead."""
    controller_adapt_flip_penalty: float | None = 10.0
    """The flip penalty of that adaptation (None: the base's last stage's own). A variant's falls are most of what
    it loses in a maze, and a fall that costs more than the ant's 2 leaves fewer of them (docs/why-defaults.md)."""
    finetune_controller: bool = False
    """Also fine-tune the controller by hindsight on the imitator's own transitions."""
    explore_steps: int = 20_000
    """Env steps of exploration for pre-training g."""
    explore: str = "random"
    """How the imitator explores to pre-train g: 'random' (Algorithm 1: random actions held `explore_hold`
    steps), 'prior' (half random, then the prior with sigma noise), 'bc' (a behavioural-cloning policy with
    sigma noise: the authors' transfer mode; needs the expert's actions). A controller always follows the prior."""
    explore_hold: int = 5
    """Steps each random exploration action is held."""
    inverse_from_demos: bool = True
    """Also pre-train g on the demonstrations when the expert has the imitator's body (Algorithm 1, line 2)."""
    inverse_hidden: int = 128
    """Width of g's residual MLP."""
    inverse_pretrain_updates: int = 4000
    """Minibatch updates of g in pre-training."""
    inverse_updates: int = 200
    """Minibatch updates of g per iteration, from the replay of the imitator's transitions."""
    inverse_batch: int = 256
    """g's minibatch size."""
    inverse_capacity: int = 200_000
    """Transitions g's replay holds."""

    # Action prior and policy pre-training (Section 4.5)
    policy: str = "auto"
    """'mlp' (the paper: a fresh MLP pre-trained onto the prior), 'subgoal' (a trainable copy of the controller
    steered at f's subgoals; needs `controller`), or 'auto' (subgoal when a controller is given)."""
    sigma: float = 0.1
    """Std of the action prior N(g(s, f(s)), sigma^2), and of the policy pre-trained onto it."""
    pretrain_updates: int = 2000
    """Minibatch updates fitting the policy's mean to the prior's."""
    pretrain_lr: float = 1e-3
    """Adam's step size when the policy is pre-trained onto the prior."""
    pretrain_rounds: int = 0
    """Rounds of DAgger after the pre-training (an MLP policy): run it, label the states it reaches by the
    prior, fit again."""
    pretrain_round_steps: int = 5000
    """Env steps per DAgger round."""
    clip_prior: bool = True
    """Keep g and the prior's mean inside the action box [-1, 1]."""

    # Wasserstein critic (Section 4.3)
    use_wasserstein: bool = True
    """The Wasserstein reward; False trains PPO on a zero reward (ablation, Figure 4a)."""
    critic_input: str = "state"
    """What phi scores: 'state' (the paper: phi(s')) or 'transition' (phi(s, s'), beyond the paper)."""
    critic_steps: int = 30
    """Full-batch critic updates per iteration."""
    critic_hidden: tuple[int, ...] = (256, 256, 256)
    """phi's hidden widths (the authors' 3x256; the network's width, not its input, sets the critic's cost)."""
    gp_weight: float = 1.0
    """Weight of the critic's gradient penalty."""
    reward_scale: float | None = None
    """Scale of phi(s') - E_expert[phi]; None is the paper's 1/T with T the time limit."""
    absorbing_failures: bool = True
    """A failure that ends the episode (a flip) counts as staying in the failed state for ever."""
    end_on_flip: bool = False
    """On a standard task, end a training episode as a failure once the body turns upside down."""

    # PPO with the KL prior (Section 4.4)
    use_kl: bool = True
    """The KL term to the prior in PPO's objective; False drops it (ablation, Figure 4a)."""
    kl_coef: float | None = None
    """lambda, the weight of KL(pi || prior) against the clipped surrogate (the paper gives no value). None: 3.0
    for a variant of another body (its morphology names a base) steered by a controller, whose gait adapted
    near its falls is kept closer to the prior; else 1.0."""
    value_warmup: int = 5
    ppo: PPOConfig = field(default_factory=PPOConfig)

    bounds = {"beta": ">= 0", "lookahead": ">= 1", "subgoal_cells": "> 0", "min_subgoal_cells": ">= 0",
              "final_approach_cells": ">= 0", "predictor_epochs": ">= 1", "controller_steps": ">= 1",
              "controller_adapt_steps": ">= 0", "controller_adapt_flip_penalty": ">= 0", "explore_steps": ">= 0",
              "explore_hold": ">= 1",
              "inverse_hidden": ">= 1", "inverse_pretrain_updates": ">= 0", "inverse_updates": ">= 0",
              "inverse_batch": ">= 1", "inverse_capacity": ">= 1", "sigma": "> 0", "pretrain_updates": ">= 0",
              "pretrain_lr": "> 0", "pretrain_rounds": ">= 0", "pretrain_round_steps": ">= 1", "critic_steps": ">= 0",
              "critic_hidden": ">= 1", "gp_weight": ">= 0", "reward_scale": "> 0", "kl_coef": ">= 0"}

    def resolved(self) -> SAILConfig:
        """The config with every 'auto' decided from the pair, and checked."""
        space = self.state_space
        if space == "auto":
            space = "full" if self.expert == self.imitator or not self.maze else "goal"
        if space not in ("full", "goal"):
            raise ConfigError(f"state_space must be 'full', 'goal' or 'auto', got {space!r}")
        if space == "full" and self.expert != self.imitator and self.maze:
            raise ConfigError("state_space 'full' in a maze needs the expert and the imitator to have the same "
                              "body; use 'goal'")
        if space == "goal" and not self.maze:
            raise ConfigError("a Gymnasium task has no goal space: use state_space 'full'")
        if not self.maze and not self.demos:
            raise ConfigError("a Gymnasium task (maze None) needs demos: a Minari dataset of the expert")
        goal_conditioned = space == "goal" if self.goal_conditioned is None else self.goal_conditioned
        policy = ("subgoal" if self.controller else "mlp") if self.policy == "auto" else self.policy
        if policy not in ("mlp", "subgoal"):
            raise ConfigError(f"policy must be 'mlp', 'subgoal' or 'auto', got {policy!r}")
        if policy == "subgoal" and not self.controller:
            raise ConfigError("policy 'subgoal' steers the imitator's controller: give a controller")
        if self.critic_input not in ("state", "transition"):
            raise ConfigError(f"critic_input must be 'state' or 'transition', got {self.critic_input!r}")
        if self.explore not in ("random", "prior", "bc"):
            raise ConfigError(f"explore must be 'random', 'prior' or 'bc', got {self.explore!r}")
        if self.predictor not in ("vae", "mlp"):
            raise ConfigError(f"predictor must be 'vae' or 'mlp', got {self.predictor!r}")
        if self.final_approach_cells and not (space == "goal" and goal_conditioned):
            raise ConfigError("final_approach_cells needs the goal space and a goal-conditioned predictor")
        kl_coef = self.kl_coef
        if kl_coef is None:
            kl_coef = 3.0 if self.controller and get_morphology(self.imitator).base else 1.0
        ppo = dataclasses.replace(self.ppo, kl_coef=kl_coef if self.use_kl else 0.0)
        return dataclasses.replace(self, state_space=space, ppo=ppo, goal_conditioned=goal_conditioned,
                                   policy=policy, kl_coef=kl_coef)


def maze_preset_settings(maze: str | Maze, preset: str, imitator: str) -> dict[str, Any]:
    """The settings a maze's YAML changes in `preset` for `imitator` (`Maze.preset_settings`), checked against
    SAILConfig's fields."""
    spec = get_maze(maze)
    settings = spec.preset_settings(preset, imitator)
    fields = {f.name for f in dataclasses.fields(SAILConfig)}
    for key in settings:
        if key not in fields:
            raise ConfigError(f"maze {spec.name!r} ({spec.source}): a {preset} setting {key!r} is not a SAIL setting")
    return settings


def preset_for(expert: str, imitator: str, maze: str | None) -> str:
    """The preset of a pair: `cross_body` for another body in a maze, `mismatch_body` for another body on a
    standard task, `none` for one body imitating itself."""
    if expert == imitator:
        return "none"
    return "cross_body" if maze else "mismatch_body"


class SAIL(OnPolicyAlgorithm):
    """State Alignment-based Imitation Learning (Liu et al., ICLR 2020).

    ``SAIL(expert="point", imitator="ant", maze="umaze", **overrides).learn(200_000)``; any `SAILConfig` field is
    a keyword. `preset` ('auto' by default) names the preset the fields start from (`preset_for`)."""

    config_class: ClassVar[type[SAILConfig]] = SAILConfig
    name: ClassVar[str] = "sail"
    label: ClassVar[str] = "SAIL"
    pretrain_attributes: ClassVar[tuple[str, ...]] = ("_explored_states", "_explored_obs")
    config: SAILConfig

    def __init__(self, config: SAILConfig | Mapping[str, Any] | None = None, **overrides: Any):
        super().__init__(config, **overrides)
        self.pretrain_env_steps = 0

    @classmethod
    def _make_config(cls, config, overrides: Mapping[str, Any]) -> SAILConfig:
        """A `SAILConfig` as given, or one made from a mapping and keywords over their preset's values."""
        if isinstance(config, SAILConfig):
            return (config.replace(**overrides) if overrides else config).resolved()
        values = {**(config or {}), **overrides}
        name = values.get("preset", "auto")
        maze = values.get("maze", "umaze")
        if name == "auto":
            name = preset_for(values.get("expert", "point"), values.get("imitator", "point"), maze)
        preset = load_preset(name)
        if maze:  # what the maze changes in the preset, under the user's own values
            preset = merge(preset, maze_preset_settings(maze, name, values.get("imitator", "point")))
        return SAILConfig.from_dict(merge(preset, {**values, "preset": name})).resolved()

    def run_name_parts(self) -> list[str]:
        cfg = self.config
        return [self.name, cfg.expert, cfg.imitator, cfg.maze or "task"]

    # ---- setup ---------------------------------------------------------------------------------------------
    def _check_inputs(self) -> None:
        controller = self.config.controller
        if controller not in (None, "auto") and not Path(controller).is_file():
            raise XmorphError(f"controller {controller}: no such file")

    def _setup(self) -> None:
        cfg = self.config
        self.task = make_task(cfg.imitator, cfg.maze, end_on_flip=cfg.end_on_flip, eval_envs=cfg.num_envs)
        self.env, self.inputs = self.task.env, self.task.inputs
        self.space = (StateSpace.full(self.task.state_dim) if cfg.state_space == "full"
                      else StateSpace.goal(self.task.cell_size))
        self.demos = cfg.demonstrations(cfg.seed)
        if cfg.subgoal_cells:
            step = np.mean(np.concatenate([np.linalg.norm(np.diff(d.positions, axis=0), axis=1) for d in self.demos]))
            cfg = dataclasses.replace(cfg, lookahead=max(1, int(round(cfg.subgoal_cells / step))))
        if cfg.controller == "auto":
            # a controller trained or adapted first draws from torch's generator: this run's draws after it are
            # kept as they are when it finds the controller there already (the same seed, the same run)
            with torch.random.fork_rng():
                cfg = dataclasses.replace(cfg, controller=self._controller())
            tqdm.write(f"using the {cfg.imitator} controller {cfg.controller}")
        self.config = cfg
        self.expert_critic_inputs = np.concatenate([self._expert_critic_inputs(d) for d in self.demos])
        self.predictor = StatePredictor(self.space.dim, kind=cfg.predictor, beta=cfg.beta, lookahead=cfg.lookahead,
                                        residual=cfg.residual, context_dim=2 if cfg.goal_conditioned else 0,
                                        final_approach_cells=cfg.final_approach_cells)
        if cfg.controller:
            self.inverse = GoalControllerInverse(load_policy_module(cfg.controller), self.task.state_dim,
                                                 self.task.act_dim, self.task.cell_size, self.task.goal_in_obs,
                                                 capacity=cfg.inverse_capacity,
                                                 min_subgoal_cells=cfg.min_subgoal_cells)
        else:
            self.inverse = InverseDynamics(self.task.state_dim, self.task.act_dim, self.space,
                                           hidden=cfg.inverse_hidden, capacity=cfg.inverse_capacity)
        # A controller's output is the mean of a Gaussian before the env clips it, like the policy's own mean:
        # clamping it would make the KL term punish differences that the env's clipping erases.
        bounds = (None, None) if cfg.controller or not cfg.clip_prior else (-1.0, 1.0)
        self.prior = ActionPrior(self.predictor, self.inverse, self.space, sigma=cfg.sigma, low=bounds[0],
                                 high=bounds[1])
        critic_dim = self.space.dim * (2 if cfg.critic_input == "transition" else 1)
        self.critic = WassersteinCritic(critic_dim, hidden=cfg.critic_hidden, gp_weight=cfg.gp_weight,
                                        reward_scale=cfg.reward_scale or 1.0 / self.task.time_limit)
        policy = (SubgoalPolicy.from_parts(self.inverse.controller, self.predictor, self.task.obs_dim, cfg.sigma,
                                           cfg.min_subgoal_cells)
                  if cfg.policy == "subgoal" else None)
        self.ac = ActorCritic(self.task.obs_dim, self.task.act_dim, hidden=cfg.hidden, cell_size=self.task.cell_size,
                              init_log_std=float(np.log(cfg.sigma)), goal_input=self.task.goal_input, policy=policy,
                              value_hidden=cfg.value_hidden)
        self.optimizer = adam(self.ac.parameters(), lr=cfg.ppo.lr)
        self.deployed = PolicyAverage(self.ac.policy, cfg.ppo.average_decay)

    def _controller(self) -> str:
        """The imitator's shipped controller, or one trained first (resumed if an earlier run left one)."""
        cfg = self.config
        shipped = shipped_controller(cfg.imitator)
        if shipped is not None:
            return str(shipped)
        run_dir = self.run.path.parent / f"controller-{cfg.imitator}-s{cfg.seed}"
        resume = (run_dir / "config.yaml").is_file()
        adapt = (adaptation_config(cfg.imitator, cfg.seed, cfg.torch_threads, cfg.controller_adapt_flip_penalty)
                 if cfg.controller_adapt_steps else None)
        if adapt is not None:
            how, steps = f"adapting the {get_morphology(cfg.imitator).base} controller to it", cfg.controller_adapt_steps
            if not resume:  # a resumed adaptation keeps the gain its config recorded
                gain, measured = calibrate_gain(adapt)
                adapt = adapt.replace(action_gain=gain)
                shown = ", ".join(f"{m['gain']:.2f}: falls {m['fall_rate']:.0%}, {m['cells_per_100_steps']:.2f} "
                                  "cells/100 steps" for m in measured)
                tqdm.write(f"the {get_morphology(cfg.imitator).base} controller walking {cfg.imitator} at each "
                           f"gain ({shown}): fine-tuning at {gain:.2f}")
                self.run.write_json("controller_gain_calibration.json", {"gain": gain, "measured": measured})
        else:
            adapt, how, steps = (ControllerConfig(morphology=cfg.imitator, seed=cfg.seed,
                                                  torch_threads=cfg.torch_threads), "training one", cfg.controller_steps)
        tqdm.write(f"no controller is shipped with {cfg.imitator!r}: {'resuming, ' if resume else ''}{how} "
                   f"({steps} env steps) in {run_dir}; ship it for next time with `xmorph controller "
                   f"evaluate {run_dir} --ship <morphology folder>/{cfg.imitator}`")
        GoalController(adapt).learn(steps, run_dir=run_dir, resume=resume)
        return str(latest_checkpoint(run_dir))

    # ---- pre-training (Algorithm 1, lines 1-3) -------------------------------------------------------------
    def _pretrain_stages(self) -> list[tuple[str, Callable[[], None]]]:
        # f before g: the two are independent for one body, and a goal-conditioned g explores by the prior.
        return [("predictor", self.pretrain_state_predictor), ("inverse", self.pretrain_inverse_dynamics),
                ("policy", self.pretrain_policy)]

    def _init_metrics(self) -> dict[str, Any]:
        init = self.evaluate()
        save_policy(self.ac.policy, self.run.path / "checkpoints" / "pretrained.pt",  # the paper's "init"
                    config=self.config_record())
        return {"pretrain_env_steps": self.pretrain_env_steps, **{f"init/{k}": v for k, v in init.items()}}

    def pretrain_state_predictor(self) -> None:
        cfg = self.config
        seqs = [self._expert_sail_states(d) for d in self.demos]
        goals = [d.desired_goals / d.cell_size for d in self.demos] if cfg.goal_conditioned else None
        self.predictor.fit(seqs, epochs=cfg.predictor_epochs, seed=cfg.seed, contexts=goals)
        self.critic.normalizer.fit(self.expert_critic_inputs)

    def pretrain_inverse_dynamics(self) -> None:
        """g on exploratory transitions of the imitator, plus the demonstrations when the body is the same.

        With a goal-conditioned controller as g, the exploration follows the prior (the controller steered at
        the state predictor's subgoals, with noise), so the transitions are those the maze task will see."""
        cfg = self.config
        rng = np.random.default_rng([cfg.seed, 1])
        if cfg.controller:
            self._explore_by_the_prior(rng)
            return
        if cfg.explore == "bc":
            phases = [(cfg.explore_steps, self._noisy(self._behavioural_cloning_policy(), rng))]
        elif cfg.explore == "prior":
            phases = [(cfg.explore_steps // 2, None), (cfg.explore_steps - cfg.explore_steps // 2, "prior")]
        else:
            phases = [(cfg.explore_steps, None)]
        segments, obs = [], []
        for steps, behaviour in phases:
            if behaviour == "prior":  # g from the random half first: the prior needs it
                self._fit_inverse(segments, rng, with_demos=False)
                behaviour = self._noisy(self.prior_policy(), rng)
            new_segments, new_obs = self._explore(steps, rng, behaviour)
            segments, obs = segments + new_segments, obs + [new_obs]
            self.pretrain_env_steps += steps
        self._fit_inverse(segments, rng, with_demos=cfg.expert == cfg.imitator and cfg.inverse_from_demos)
        self._explored_states = np.concatenate([s[:-1] for s, _ in segments])
        self._explored_obs = np.concatenate(obs)

    def _explore_by_the_prior(self, rng: np.random.Generator) -> None:
        """With a controller as g, the prior is a Gaussian policy (the controller steered at f's subgoals, std
        sigma): `explore_steps` of it are collected as an iteration is, in the `num_envs` envs at once."""
        cfg = self.config
        prior = SubgoalPolicy.from_parts(self.inverse.controller, self.predictor, self.task.obs_dim, cfg.sigma,
                                         cfg.min_subgoal_cells)
        rollout = collect(self.collect_envs, prior, cfg.explore_steps, rng, self.task.inputs)
        self.pretrain_env_steps += cfg.explore_steps
        rollout.states = self.task.states_from_inputs(rollout.obs)
        rollout.next_states = self.task.states_from_inputs(rollout.next_obs)
        if cfg.clip_prior:  # what g learns from (`clip_prior`): the actions the env applied
            rollout.actions = np.clip(rollout.actions, -1.0, 1.0)
        self._fit_inverse(rollout.segments(), rng, with_demos=cfg.expert == cfg.imitator and cfg.inverse_from_demos)
        self._explored_states, self._explored_obs = rollout.states, rollout.obs

    def pretrain_policy(self) -> None:
        """Fit the policy mean to the prior mean g(s, f(s)) and its std to sigma (Section 4.5). A `SubgoalPolicy`
        is the prior already once it holds the trained f; only the value network's input statistics are fit."""
        cfg = self.config
        if cfg.policy == "subgoal":
            self.ac.policy.predictor.load_state_dict(self.predictor.state_dict())
            self.ac.policy.normalizer.fit(self._explored_obs)
            return
        if cfg.state_space == "full":  # the expert's states are states of this body too
            obs = np.concatenate([d.policy_inputs() for d in self.demos])
            states = np.concatenate([d.states for d in self.demos])
            if cfg.expert != cfg.imitator:
                # A mismatch body leaves the expert's states at once: the prior must also hold where it goes.
                obs = np.concatenate([obs, self._explored_obs])
                states = np.concatenate([states, self._explored_states])
        else:  # another body's demonstrations cannot be observed by this policy: use the imitator's own states
            obs, states = self._explored_obs, self._explored_states
        self.ac.policy.normalizer.fit(obs)
        opt = adam(self.ac.policy.mean.parameters(), lr=cfg.pretrain_lr)
        gen = torch.Generator().manual_seed(cfg.seed)
        self._fit_policy_to_prior(obs, states, opt, gen)
        rng = np.random.default_rng([cfg.seed, 3])
        for _ in range(cfg.pretrain_rounds):  # DAgger: the states the policy itself reaches, labelled by the prior
            segments, new_obs = self._explore(cfg.pretrain_round_steps, rng,
                                              self._noisy(self.ac.policy.frozen_act(), rng))
            self.pretrain_env_steps += cfg.pretrain_round_steps
            if self._learns_inverse:
                self.inverse.add(*transitions([s for s, _ in segments], [a for _, a in segments], self.space,
                                              cfg.lookahead))
            obs = np.concatenate([obs, new_obs])
            states = np.concatenate([states, *[s[:-1] for s, _ in segments]])
            self._fit_policy_to_prior(obs, states, opt, gen)
        with torch.no_grad():
            self.ac.policy.log_std.fill_(float(np.log(cfg.sigma)))

    def _fit_inverse(self, segments: list[tuple[np.ndarray, np.ndarray]], rng: np.random.Generator,
                     with_demos: bool) -> None:
        """Fit g's input statistics on the explored states, add the transitions, `inverse_pretrain_updates`."""
        cfg = self.config
        states = [s for s, _ in segments]
        actions = [a for _, a in segments]
        if with_demos:
            states += [d.states for d in self.demos]
            actions += [d.actions for d in self.demos]
        self.inverse.fit_normalizers(np.concatenate(states))
        if self._learns_inverse:
            self.inverse.add(*transitions(states, actions, self.space, cfg.lookahead))
            self.inverse.update(cfg.inverse_pretrain_updates, cfg.inverse_batch, rng)

    def _fit_policy_to_prior(self, obs: np.ndarray, states: np.ndarray, opt: torch.optim.Optimizer,
                             gen: torch.Generator) -> None:
        """`pretrain_updates` minibatch steps of the policy mean onto the prior mean g(s, f(s)) at these states."""
        obs_t = as_tensor(obs)
        target = self.prior.mean(as_tensor(states), self._goals(obs_t))
        for _ in range(self.config.pretrain_updates):
            idx = torch.randint(len(obs_t), (256,), generator=gen)
            loss = (self.ac.policy(obs_t[idx])[0] - target[idx]).pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()

    def _behavioural_cloning_policy(self):
        """The mean of a BC policy on the demonstrations (`explore='bc'`), as ``policy(obs) -> action``."""
        bc = ActorCritic(self.task.obs_dim, self.task.act_dim, hidden=self.config.hidden,
                         cell_size=self.task.cell_size, goal_input=self.task.goal_input)
        behavioural_cloning(self.demos, bc, BCConfig(seed=self.config.seed))
        return bc.policy.frozen_act()

    def _noisy(self, policy, rng: np.random.Generator):
        """``policy`` with Gaussian action noise of std sigma, for exploring."""
        return lambda obs: policy(obs) + self.config.sigma * rng.standard_normal(self.task.act_dim)

    def _explore(self, steps: int, rng: np.random.Generator,
                 behaviour=None) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
        """`behaviour(obs)`, or random actions each held for `explore_hold` steps, in the imitator's task:
        the (states, actions) of each episode piece, and the policy inputs of every step."""
        segments, states, actions, obs_list = [], [], [], []
        obs, _ = self.env.reset(seed=int(rng.integers(2**31)))
        action = rng.uniform(-1, 1, self.task.act_dim)
        for t in range(steps):
            if behaviour is not None:
                action = behaviour(obs)
            elif t % self.config.explore_hold == 0:
                action = rng.uniform(-1, 1, self.task.act_dim)
            applied = np.clip(action, -1.0, 1.0)
            states.append(self.task.state(obs))
            obs_list.append(self.task.inputs(obs))
            actions.append(applied if self.config.clip_prior else action)  # what g learns from (`clip_prior`)
            obs, _, terminated, truncated, _ = self.env.step(applied)
            if terminated or truncated or t == steps - 1:
                states.append(self.task.state(obs))
                segments.append((np.array(states), np.array(actions)))
                states, actions = [], []
                if terminated or truncated:
                    obs, _ = self.env.reset()
        return segments, np.array(obs_list)

    # ---- one iteration (Algorithm 1, lines 4-9) ------------------------------------------------------------
    def _collect(self, rng: np.random.Generator) -> Rollout:
        rollout = collect(self.collect_envs, self.ac.policy, self.config.steps_per_iteration, rng,
                          self.task.inputs)
        rollout.states = self.task.states_from_inputs(rollout.obs).astype(np.float32)
        rollout.next_states = self.task.states_from_inputs(rollout.next_obs).astype(np.float32)
        return rollout

    def _rewards(self, rollout: Rollout, gen: torch.Generator) -> tuple[np.ndarray, dict[str, float]]:
        """Train phi on expert vs imitator states; r = scale * (phi(s') - E_expert[phi]), or with
        `critic_input='transition'` phi on (s, s') pairs."""
        with self._timed("critic"):
            imitator = self.space(rollout.next_states)
            if self.config.critic_input == "transition":
                imitator = np.concatenate([self.space(rollout.states), imitator], axis=1)
            expert = self.expert_critic_inputs
            if not self.config.use_wasserstein:
                return (np.zeros(len(rollout.actions), np.float32),
                        {"wasserstein": self.critic.wasserstein(expert, imitator)})
            w = self.critic.fit(expert, imitator, steps=self.config.critic_steps,
                                seed=self.config.seed * 100_003 + self.iteration)
            rewards = self.critic.reward(imitator).numpy()
            if self.config.absorbing_failures and rollout.failed is not None:
                rewards = absorb_failures(rewards, rollout.failed, self.config.ppo.gamma)
        return rewards, {"wasserstein": w}

    def _between(self, rollout: Rollout, rng: np.random.Generator) -> dict[str, float]:
        """Refit g on a replay of the imitator's own transitions."""
        if not self._learns_inverse:
            return {}
        with self._timed("inverse"):
            segments = rollout.segments()
            self.inverse.add(*transitions([s for s, _ in segments], [a for _, a in segments], self.space,
                                          self.config.lookahead))
            loss = self.inverse.update(self.config.inverse_updates, self.config.inverse_batch, rng)
        return {"inverse_loss": loss}

    def _prior(self, rollout: Rollout) -> tuple[torch.Tensor, torch.Tensor]:
        # once per iteration, after g's update
        mean = self.prior.mean(as_tensor(rollout.states), self._goals(as_tensor(rollout.obs)))
        return mean, self.prior.std(mean)

    @property
    def _learns_inverse(self) -> bool:
        return not self.config.controller or self.config.finetune_controller

    def prior_policy(self):
        """``policy(obs) -> action``: the mean of the action prior, g(s, f(s)), with no policy network; for the
        cross-morphology task, the controller following the state predictor's subgoals."""
        def act(obs: dict[str, np.ndarray]) -> np.ndarray:
            x = as_tensor(self.task.inputs(obs)[None])
            mean = self.prior.mean(as_tensor(self.task.state(obs)[None]), self._goals(x))[0].numpy()
            return np.clip(mean.astype(np.float64), -1.0, 1.0)

        return act

    # ---- helpers -------------------------------------------------------------------------------------------
    def _expert_sail_states(self, demo: Trajectory) -> np.ndarray:
        """The expert's states in the SAIL space: its whole state (same body) or its goal-space positions."""
        return self.space(demo.states) if self.config.state_space == "full" else demo.positions

    def _expert_critic_inputs(self, demo: Trajectory) -> np.ndarray:
        """What phi sees of the expert: its SAIL states, or their consecutive pairs (`critic_input`)."""
        states = self._expert_sail_states(demo)
        return states if self.config.critic_input == "state" else np.concatenate([states[:-1], states[1:]], axis=1)

    def _goals(self, inputs: torch.Tensor) -> torch.Tensor | None:
        """The goal (cells) of policy inputs [observation, position/cell, goal/cell], if f is conditioned on it."""
        return self.task.goals_from_inputs(inputs) if self.config.goal_conditioned else None

    # ---- checkpoints ---------------------------------------------------------------------------------------
    def _parts(self) -> dict[str, Stateful]:
        return {"predictor": self.predictor, "inverse": self.inverse, "inverse_optimizer": self.inverse.optimizer,
                "inverse_replay": self.inverse.replay, "critic": self.critic,
                "critic_optimizer": self.critic.optimizer}

    def _counters(self) -> dict[str, Any]:
        return {"pretrain_env_steps": self.pretrain_env_steps}

    def _load_counters(self, state: Mapping[str, Any]) -> None:
        self.pretrain_env_steps = state["pretrain_env_steps"]


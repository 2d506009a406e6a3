"""The SAIL trainer: Algorithm 1 of the paper, top to bottom.

    pre-train the state predictor f    (expert state sequences)
    pre-train the inverse dynamics g   (exploration transitions; plus demonstrations if the body is the same)
                                       -> action prior N(g(s, f(s)), sigma^2)
    pre-train the policy on the prior  (mean and log-std)        -> "init"
    for each iteration:
        collect 2048 steps with the stochastic policy
        train the Wasserstein critic on expert vs imitator states, relabel the rewards
        update g from a replay of the imitator's transitions
        PPO update with the KL prior (policy frozen while the value net warms up)

Every iteration draws its randomness from (seed, iteration) alone and the whole state is checkpointed, so a run
killed and resumed gives the same result as one that was never interrupted.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm.auto import tqdm

from xmorph.baselines.bc import BCConfig, behavioural_cloning
from xmorph.demos import Trajectory
from xmorph.errors import XmorphError
from xmorph.rl.policy import load_policy_module, policy_entry, save_policy
from xmorph.runs import Run, Stateful
from xmorph.sail.critic import WassersteinCritic
from xmorph.sail.inverse import GoalControllerInverse, InverseDynamics, transitions
from xmorph.rl.nets import as_tensor
from xmorph.rl.ppo import ActorCritic, PolicyAverage, PPOConfig, RunConfig, ppo_update, progress_remaining
from xmorph.sail.prior import ActionPrior
from xmorph.rl.rollout import Rollout, absorb_failures, collect, ppo_batch
from xmorph.sail.spaces import StateSpace
from xmorph.sail.subgoal_policy import SubgoalPolicy
from xmorph.sail.vae import StatePredictor
from xmorph.tasks import expert_demonstrations, make_task

CROSS_BODY_SUBGOALS = {"subgoal_cells": 0.4, "min_subgoal_cells": 0.4, "final_approach_cells": 0.5,
                       "demo_noise": 0.6, "predictor": "mlp"}
"""How another body with a controller follows the expert's goal-space path (what `xmorph train` and the antmaze
benchmarks use): subgoals 0.4 cells ahead of the expert whatever its control rate, aimed through once closer
than 0.4 cells, the goal itself as the subgoal within 0.5 cells of it, noisier point demonstrations (action
noise 0.6): clean ones all keep to the corridors' centre lines, so f never sees the way back from off them and
an ant that drifted to a wall's edge was led along it (and caught on its corner); and a plain MLP as f instead
of the paper's VAE: the init (the shipped controller at gain 0.7 following f, 100 episodes per seed, seeds 0-4)
scored 0.84, 0.87, 0.90, 0.87, 0.91 with the MLP against 0.85, 0.89, 0.72, 0.90, 0.85 with the VAE
(benchmarks/results/antmaze_init_mlp.json, antmaze_gain07_noise06.json, antmaze_init_heldout.json; beta 0.2:
0.68, 0.87, 0.75, 0.82, 0.86, antmaze_init_beta02.json): the VAE's latent noise in training made f's
subgoals differ more from seed to seed, and one seed's f in three led the ant astray. Chosen on the ant's init
in the U-maze, 3 seeds x 100 episodes (benchmarks/results/antmaze_*.json): 0.75 (0.78, 0.77, 0.70) with the
first three against 0.67 with aiming through at 0.3 and no final approach; with the demo noise 0.77 (0.82,
0.81, 0.67), and with the controller at gain 0.7 as shipped 0.77 at noise 0.1 and 0.82 (0.85, 0.89, 0.72) at
0.6."""


@dataclass
class SAILConfig(RunConfig):
    """Every knob of a SAIL run. The resolved config is written to the run folder."""

    expert: str = "point"
    imitator: str = "point"
    maze: str | None = "umaze"
    """The maze, or None for the imitator's standard Gymnasium task (its morphology's `task`, e.g. Ant-v5),
    which needs `demos`: a Minari dataset of the expert on its own standard task."""
    demos: str | None = None
    """A Minari dataset (folder or id); None generates `num_demos` scripted demonstrations."""
    num_demos: int = 50
    demo_noise: float = 0.1
    seed: int = 0
    state_space: str = "auto"
    """'full' (the whole body state, same body only), 'goal' (x, y in cells), or 'auto' (full if same body)."""

    # State predictor f (Section 4.2)
    predictor: str = "vae"
    """'vae' (the paper) or 'mlp' (the ablation 'None' of Table 3)."""
    beta: float = 0.05
    lookahead: int = 1
    """Predict k control steps ahead (k=1 is the paper's next state). For one body keep 1: with k > 1 the
    action that leads from s_t to s_t+k is ambiguous and g, refit on the policy's own rollouts, drifts
    (benchmarks/results/lookahead_point_umaze.json: point -> point, 30 iterations, the Wasserstein estimate
    grew from 0.48 to 1.4 with k=5, and stayed between 0.06 and 0.18 with k=1). k > 1 is for subgoals handed
    to another body's goal-conditioned controller."""
    subgoal_cells: float | None = None
    """If set, the lookahead is chosen so that the expert moves this far (goal-space cells) in k steps on
    average: subgoals defined in distance, for bodies that run at different control rates."""
    min_subgoal_cells: float = 0.0
    """Across bodies: subgoals closer than this (cells) are pushed out to it along their direction before the
    controller sees them, so the body walks through a close subgoal (the maze goal at the end) instead of slowing
    down short of it (`xmorph.rl.policy.aim_through`). 0 hands the controller f's subgoals as they are."""
    final_approach_cells: float = 0.0
    """Within this many cells of the goal, the subgoal is the goal itself rather than f's proposal (goal space and
    a goal-conditioned f only; see `xmorph.sail.vae`). 0 always follows f."""
    residual: bool = True
    goal_conditioned: bool | None = None
    """Condition f on the task's goal, f(s, goal). None: yes in the goal space (another body's subgoals must lead
    to this episode's goal, which moves between episodes), no for one body in its full state space."""
    predictor_epochs: int = 100

    # Inverse dynamics g
    controller: str | None = None
    """A goal-conditioned controller checkpoint of the imitator's body (`xmorph controller`): used as g when
    the expert is another body, then fine-tuned online. Without one, g is a fresh `InverseDynamics`."""
    finetune_controller: bool = False
    """Also fine-tune the controller by hindsight (the position reached k steps later is the subgoal the action
    was good for). Off by default: for the ant, regressing onto its own noisy k-step transitions turns a gait
    learnt by RL into an average of actions."""
    explore_steps: int | None = None
    """Env steps of exploration for pre-training g (see `explore`). None: 50,000 for a mismatch body (as the
    authors' transfer mode, 50k transitions of a BC policy), else 20,000. g of an 8-joint ant needs the data: on
    the heavy ant (seeds 0-2, 20 episodes each) the prior g(s, f(s)) acting alone scored 521 / 305 / 395 from 20k
    steps and 1726 / 1819 / 1413 from 50k, the policy pre-trained on it (SAIL's init) 1087 / 329 / 299 and
    1192 / 832 / 1085 (benchmarks/results/mismatch_explore_ant_{20k,50k}.json)."""
    explore: str = "auto"
    """How the imitator explores to pre-train g (with a controller as g, it always follows the prior):
    'random' (Algorithm 1: random actions held for `explore_hold` steps); 'prior' (the first half random; then
    g is fit and the second half follows the prior g(s, f(s)) with sigma noise, so g also learns the states the
    prior leads to, which random actions rarely reach: a swimmer that swims); or 'bc' (the authors' code's
    transfer mode: a behavioural-cloning policy of the demonstrations' actions, with sigma noise; needs a shared
    action space and expert actions); 'auto': 'bc' for a mismatch body (another body's dynamics, the expert's
    actions), else 'random'. The init it gives (the prior-pretrained policy, 20 episodes, seed 0; random /
    prior / bc), with the previous swimmer expert (return 180.8): heavy_swimmer 1.6 / 29.9 / 137.9,
    light_swimmer -5.5 / 34.3 / 44.6, disabled_swimmer 9.7 / 33.1 / 135.0
    (benchmarks/results/mismatch_explore.json)."""
    explore_hold: int = 5
    inverse_from_demos: bool = True
    """Also pre-train g on the demonstrations when the expert has the imitator's body (Algorithm 1, line 2)."""
    inverse_hidden: int = 128
    inverse_pretrain_updates: int = 4000
    inverse_updates: int = 200
    """Minibatch updates of g per iteration, from the replay of the imitator's transitions."""
    inverse_batch: int = 256
    inverse_capacity: int = 200_000

    # Action prior and policy pre-training
    policy: str = "auto"
    """'mlp' (the paper: a fresh MLP pre-trained onto the prior), 'subgoal' (a trainable copy of the controller
    steered at f's subgoals, equal to the prior from the start; needs `controller`), or 'auto' (subgoal when a
    controller is given)."""
    sigma: float | None = None
    """Std of the action prior N(g(s, f(s)), sigma^2), and of the policy pre-trained onto it. None: the paper's
    0.1, except for a mismatch body (another body's dynamics in the full state space): 0.3, the std the
    baselines' policies start from: at 0.1, PPO's first updates from the pre-trained policy move it by several
    nats and the heavy swimmer's return collapsed (300k steps, seed 0, heavy / light / disabled swimmer, with
    the previous swimmer expert (return 180.8): 25.3 / 54.9 / 113.7 with 0.1, 134.0 / 56.9 / 99.4 with 0.3, the
    last two within their runs' swings; benchmarks/results/mismatch_swimmer{,_sail_sigma03}.md at commit
    f09123e). Across bodies, 0.1 is the shipped controller's own std."""
    pretrain_updates: int = 2000
    pretrain_lr: float = 1e-3
    """Adam's step size when the policy is pre-trained onto the prior (Section 4.5)."""
    pretrain_rounds: int | None = None
    """Rounds of DAgger after the policy's pre-training (an MLP policy only): each runs the pre-trained policy,
    with sigma noise, for `pretrain_round_steps` steps in the imitator's task, adds the states it reached,
    labelled by the prior, to the pre-training set (and the transitions to g's replay) and fits the policy
    again. The paper does not say on which states the policy is fit to the prior; fit only where the expert and
    the exploration went, the policy leaves them and the prior's guidance with them. None: 2 for a mismatch body,
    else 0. With 50k exploration steps, SAIL's init (seeds 0-2, 20 episodes each) went from 1192 / 832 / 1085 to
    1086 / 992 / 1392 on the heavy ant and from 811 / 1100 / 582 to 807 / 1144 / 1088 on the disabled one
    (benchmarks/results/mismatch_explore_ant_50k{,_dagger2}.json); the prior itself scores 1726 / 1819 / 1413
    and 711 / 458 / 553."""
    pretrain_round_steps: int = 5000
    clip_prior: bool = True
    """Keep g and the prior inside the action box [-1, 1]: exploration's actions are stored as the env applies
    them and the prior's mean is clamped. False: g also learns from exploration's actions as drawn and the
    prior's mean may leave the box, as the policy's own mean may (the env clips both alike). Worse: on the heavy
    swimmer (seed 0, target_kl 0.02) it ended at 190.6 against 240.2, its evaluations swinging between 35 and 225
    (benchmarks/results/mismatch_heavy_swimmer_sail_{unclipped,tkl002}.json). The box is not
    what holds that swimmer back either: SAIL's policies saturate 38-50% of their action entries against GAIL's
    85% and the expert's 82% on its own body, but SAIL's init with its actions scaled by 1.3-10 saturates 86-98%
    and scores 218-224 against 234 as it is (action_saturation_heavy_swimmer.json): its gait's timing differs
    (joint angles spread 0.76 / 0.80 against GAIL's 0.61 / 0.67 and the expert's 0.56 / 0.62)."""

    # Wasserstein critic (Section 4.3)
    use_wasserstein: bool = True
    critic_input: str = "state"
    """What phi scores: 'state' (the paper: phi(s'), expert states against the imitator's) or 'transition'
    (phi(s, s') on consecutive states, as state-only adversarial imitation does, GAIfO): beyond the paper, for a
    body whose dynamics differ from the expert's, the pair says how it moves and not only where it is. On the
    heavy swimmer (seed 0) it ended at 240.5 against 235.1 with states, both at its init's level (234; runs at
    e7f5bba, which also fit g on clipped samples: benchmarks/results/mismatch_heavy_swimmer_sail_{transition,
    gclip}.json)."""
    critic_steps: int = 30
    gp_weight: float = 1.0
    reward_scale: float | None = None
    """Scale of phi(s') - E_expert[phi]; None is the paper's 1/T with T the time limit."""
    absorbing_failures: bool = True
    """A failure that ends the episode (a flip) counts as staying in the failed state for ever: its step's
    reward r becomes r / (1 - gamma). The Wasserstein reward is negative on average on the imitator's states,
    so without this, ending an episode by falling over pays (the reward bias that Kostrikov et al.'s
    absorbing states remove in adversarial imitation)."""
    end_on_flip: bool = False
    """On a standard task, end a training episode as a failure once the body turns upside down
    (`xmorph.tasks.EndOnFlip`; Ant-v5 goes on with a flipped ant that cannot right itself). The evaluation
    runs the standard task. The table's disabled ants flip in 25-40% of their episodes
    (benchmarks/results/failure_modes_ant_sail_s11.json); with this on (seeds 0-2) they flipped in 72% and
    scored 786.8 +- 343.0 against 899.2 +- 95.8 (mismatch_disabled_ant_sail_endflip_s15.json); perhaps
    since a flip then costs its own step's reward for ever (`absorbing_failures`), which may be milder than
    the flipped ant's later states (a guess, not measured)."""

    # PPO with KL prior (Section 4.4)
    use_kl: bool = True
    kl_coef: float | None = None
    """lambda, the weight of KL(pi || prior) in PPO's policy loss, against the clipped surrogate of normalised
    advantages (the paper gives no value). None: 0.1 for a mismatch body (another body's dynamics in the full
    state space), else 1.0. A mismatch body's prior is fit to where the expert went and can carry a failure of
    its own: the disabled ant's inits flip in 45-70% of their episodes, and at 1.0 PPO stayed near them.
    300k steps per run, 0.1 against 1.0, mean +- std over seeds 0-2 (swimmers 0, 1), the ants with target_kl
    0.02: disabled ant 1568.0 +- 330.0 against 899.2 +- 95.8 (held-out seeds 3, 4: 1679.7 / 1594.7; without the
    KL prior, seed 0: 978.9), heavy ant at sigma 0.1 3437.8 +- 187.1 against 3155.4 +- 268.1, light ant
    2594.5 +- 216.1 against 2679.6 +- 374.0 (within its seeds' spread), disabled swimmer 303.4 +- 1.1 against
    290.0 +- 1.5, heavy swimmer 238.4 +- 2.7 against 174.0 +- 49.3, light swimmer 377.4 +- 0.3 against 369.9 +-
    1.1 (benchmarks/results/mismatch_*_kl01_*.json; at 1.0 mismatch_{ant_sail_s11_3seeds,
    heavy_ant_sail_sigma01_s15,light_ant_sail_s12_3seeds,swimmer_sail_s12}.json; the flips
    failure_modes_disabled_ant_{init,sail_kl01}_s16.json).
    Not the heavy ant's lever: at sigma 0.3 (seed 0) it scored 1844.7 at 0.1 against 1808.7 +- 225.2."""
    iterations: int = 100
    steps_per_iteration: int = 2048
    value_warmup: int = 5
    """Iterations at the start in which only the value network learns."""
    hidden: tuple[int, ...] = (256, 256, 256)
    ppo: PPOConfig = field(default_factory=PPOConfig)

    # Bookkeeping
    torch_threads: int | None = None
    """Threads for torch on the CPU; None keeps torch's default. Use 1 when several runs share a machine:
    torch's threads spin while waiting, and two runs with two threads each on two cores slow down many times."""
    eval_every: int = 10
    eval_episodes: int = 20
    checkpoint_every: int = 10

    def resolved(self) -> SAILConfig:
        space = self.state_space
        if space == "auto":
            space = "full" if self.expert == self.imitator or not self.maze else "goal"
        if space == "full" and self.expert != self.imitator and self.maze:
            raise XmorphError("state_space 'full' in a maze needs the expert and the imitator to have the same "
                              "body; use 'goal'")
        if space == "goal" and not self.maze:
            raise XmorphError("a Gymnasium task has no goal space: use state_space 'full'")
        if not self.maze and not self.demos:
            raise XmorphError("a Gymnasium task (maze None) needs demos: a Minari dataset of the expert")
        goal_conditioned = space == "goal" if self.goal_conditioned is None else self.goal_conditioned
        policy = ("subgoal" if self.controller else "mlp") if self.policy == "auto" else self.policy
        if policy not in ("mlp", "subgoal"):
            raise XmorphError(f"policy must be 'mlp', 'subgoal' or 'auto', got {policy!r}")
        if policy == "subgoal" and not self.controller:
            raise XmorphError("policy 'subgoal' steers the imitator's controller: give a controller")
        mismatch_body = space == "full" and self.expert != self.imitator
        kl_coef = (0.1 if mismatch_body else 1.0) if self.kl_coef is None else self.kl_coef
        if kl_coef < 0:
            raise XmorphError(f"kl_coef must be >= 0, got {kl_coef}")
        ppo = dataclasses.replace(self.ppo, kl_coef=kl_coef if self.use_kl else 0.0)
        sigma = (0.3 if mismatch_body else 0.1) if self.sigma is None else self.sigma
        if sigma <= 0:
            raise XmorphError(f"sigma must be positive, got {sigma}")
        explore_steps = (50_000 if mismatch_body else 20_000) if self.explore_steps is None else self.explore_steps
        if explore_steps < 0:
            raise XmorphError(f"explore_steps must be >= 0, got {explore_steps}")
        rounds = (2 if mismatch_body else 0) if self.pretrain_rounds is None else self.pretrain_rounds
        if rounds < 0:
            raise XmorphError(f"pretrain_rounds must be >= 0, got {rounds}")
        if self.critic_input not in ("state", "transition"):
            raise XmorphError(f"critic_input must be 'state' or 'transition', got {self.critic_input!r}")
        explore = self.explore
        if explore == "auto":
            explore = "bc" if mismatch_body else "random"
        if explore not in ("random", "prior", "bc"):
            raise XmorphError(f"explore must be 'random', 'prior', 'bc' or 'auto', got {self.explore!r}")
        if self.final_approach_cells and not (space == "goal" and goal_conditioned):
            raise XmorphError("final_approach_cells needs the goal space and a goal-conditioned predictor")
        return dataclasses.replace(self, state_space=space, ppo=ppo, hidden=tuple(self.hidden),
                                   goal_conditioned=goal_conditioned, policy=policy, explore=explore,
                                   sigma=sigma, explore_steps=explore_steps, pretrain_rounds=rounds,
                                   kl_coef=kl_coef)


class SAILTrainer:
    def __init__(self, config: SAILConfig, run: Run):
        self.cfg = config.resolved()
        self.run = run
        cfg = self.cfg
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        self.task = make_task(cfg.imitator, cfg.maze, end_on_flip=cfg.end_on_flip)
        self.env, self.eval_env = self.task.env, self.task.eval_env
        self.cell_size, self.goal_in_obs = self.task.cell_size, self.task.goal_in_obs
        self.time_limit = self.task.time_limit
        self.obs_dim, self.state_dim, self.act_dim = self.task.obs_dim, self.task.state_dim, self.task.act_dim
        self.space = (StateSpace.full(self.state_dim) if cfg.state_space == "full"
                      else StateSpace.goal(self.cell_size))

        self.demos = self._load_demos()
        if cfg.subgoal_cells:
            step = np.mean(np.concatenate([np.linalg.norm(np.diff(d.positions, axis=0), axis=1) for d in self.demos]))
            self.cfg = cfg = dataclasses.replace(cfg, lookahead=max(1, int(round(cfg.subgoal_cells / step))))
        self.expert_critic_inputs = np.concatenate([self._expert_critic_inputs(d) for d in self.demos])
        self.predictor = StatePredictor(self.space.dim, kind=cfg.predictor, beta=cfg.beta,
                                        lookahead=cfg.lookahead, residual=cfg.residual,
                                        context_dim=2 if cfg.goal_conditioned else 0,
                                        final_approach_cells=cfg.final_approach_cells)
        if cfg.controller:
            self.inverse = GoalControllerInverse(load_policy_module(cfg.controller), self.state_dim, self.act_dim,
                                                 self.cell_size, self.goal_in_obs, capacity=cfg.inverse_capacity,
                                                 min_subgoal_cells=cfg.min_subgoal_cells)
        else:
            self.inverse = InverseDynamics(self.state_dim, self.act_dim, self.space, hidden=cfg.inverse_hidden,
                                           capacity=cfg.inverse_capacity)
        # A controller's output is the mean of a Gaussian before the env clips it, like the policy's own mean:
        # clamping it would make the KL term punish differences that the env's clipping erases.
        bounds = (None, None) if cfg.controller or not cfg.clip_prior else (-1.0, 1.0)
        self.prior = ActionPrior(self.predictor, self.inverse, self.space, sigma=cfg.sigma, low=bounds[0],
                                 high=bounds[1])
        critic_dim = self.space.dim * (2 if cfg.critic_input == "transition" else 1)
        self.critic = WassersteinCritic(critic_dim, gp_weight=cfg.gp_weight,
                                        reward_scale=cfg.reward_scale or 1.0 / self.time_limit)
        policy = (SubgoalPolicy.from_parts(self.inverse.controller, self.predictor, self.obs_dim, cfg.sigma,
                                           cfg.min_subgoal_cells)
                  if cfg.policy == "subgoal" else None)
        self.ac = ActorCritic(self.obs_dim, self.act_dim, hidden=cfg.hidden, cell_size=self.cell_size,
                              init_log_std=float(np.log(cfg.sigma)), goal_input=self.task.goal_input,
                              policy=policy)
        self.optimizer = torch.optim.Adam(self.ac.parameters(), lr=cfg.ppo.lr)
        self.deployed = PolicyAverage(self.ac.policy, cfg.ppo.average_decay)
        self.iteration = 0
        self.env_steps = 0
        self.pretrain_env_steps = 0
        self.timings: dict[str, float] = {}

    # ---- Algorithm 1 ----------------------------------------------------------------------------------------
    def train(self, resume: bool = False, progress: bool = True) -> dict[str, Any]:
        cfg = self.cfg
        if resume and self.load():
            tqdm.write(f"resumed {self.run.path} at iteration {self.iteration}")
        else:
            # f before g: the two are independent for one body, and a goal-conditioned g explores by the prior.
            with self._timed("pretrain_predictor"):
                self.pretrain_state_predictor()
            with self._timed("pretrain_inverse"):
                self.pretrain_inverse_dynamics()
            with self._timed("pretrain_policy"):
                self.pretrain_policy()
            self.deployed.restart(self.ac.policy)
            init = self.evaluate()
            self.run.log(0, env_steps=0, pretrain_env_steps=self.pretrain_env_steps,
                         **{f"init/{k}": v for k, v in init.items()})
            save_policy(self.ac.policy, self.run.path / "checkpoints" / "pretrained.pt")  # the paper's "init"
            self.save()
        bar = tqdm(total=cfg.iterations, initial=self.iteration, desc="SAIL", unit="it", disable=not progress)
        while self.iteration < cfg.iterations:
            self.iteration += 1
            it_start = time.perf_counter()
            rng, gen = self._iteration_rngs()
            with self._timed("collect"):
                rollout = self.collect(rng)
            # the part of "collect" spent inside env.step and reset: the rest is the overhead of acting
            self.timings["collect_in_env"] = self.timings.get("collect_in_env", 0.0) + rollout.env_seconds
            with self._timed("critic"):
                rewards, w_estimate = self.relabel_rewards(rollout)
            with self._timed("inverse"):
                inverse_loss = self.update_inverse_dynamics(rollout, rng)
            with self._timed("ppo"):
                stats = self.update_policy(rollout, rewards, gen)
            self.deployed.update(self.ac.policy)
            self.env_steps += len(rollout.actions)
            metrics = {"env_steps": self.env_steps, "wasserstein": w_estimate,
                       **({} if inverse_loss is None else {"inverse_loss": inverse_loss}),
                       "reward_mean": float(rewards.mean()), "train_success_rate": _mean(rollout.successes),
                       "iteration_seconds": time.perf_counter() - it_start, **stats}
            if self.iteration % cfg.eval_every == 0 or self.iteration == cfg.iterations:
                metrics.update({f"eval/{k}": v for k, v in self.evaluate().items()})
            if self.iteration == cfg.iterations and self.deployed.averaging:  # what the average is worth
                metrics.update({f"eval_last_policy/{k}": v for k, v in self.evaluate(policy=self.ac.policy).items()})
            self.run.log(self.iteration, **metrics)
            if self.iteration % cfg.checkpoint_every == 0 or self.iteration == cfg.iterations:
                self.save()
            bar.update(1)
            bar.set_postfix(success=metrics.get("eval/success_rate", metrics["train_success_rate"]),
                            W=f"{w_estimate:.3f}")
        bar.close()
        return self.run.metrics()[-1]

    # ---- pre-training ---------------------------------------------------------------------------------------
    def pretrain_inverse_dynamics(self) -> None:
        """g on exploratory transitions of the imitator, plus the demonstrations when the body is the same.

        With a goal-conditioned controller as g, the exploration follows the prior (the controller steered at
        the state predictor's subgoals, with noise), so the transitions are those the maze task will see."""
        cfg = self.cfg
        rng = np.random.default_rng([cfg.seed, 1])

        if cfg.controller:
            phases = [(cfg.explore_steps, self._noisy(self.prior_policy(), rng))]
        elif cfg.explore == "bc":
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

    def _noisy(self, policy, rng: np.random.Generator):
        """``policy`` with Gaussian action noise of std sigma, for exploring."""
        return lambda obs: policy(obs) + self.cfg.sigma * rng.standard_normal(self.act_dim)

    def _fit_inverse(self, segments: list[tuple[np.ndarray, np.ndarray]], rng: np.random.Generator,
                     with_demos: bool) -> None:
        """Fit g's input statistics on the explored states, add the transitions, `inverse_pretrain_updates`."""
        cfg = self.cfg
        states = [s for s, _ in segments]
        actions = [a for _, a in segments]
        if with_demos:
            states += [d.states for d in self.demos]
            actions += [d.actions for d in self.demos]
        self.inverse.fit_normalizers(np.concatenate(states))
        if self._learns_inverse:
            self.inverse.add(*transitions(states, actions, self.space, cfg.lookahead))
            self.inverse.update(cfg.inverse_pretrain_updates, cfg.inverse_batch, rng)

    def _behavioural_cloning_policy(self):
        """The mean of a BC policy on the demonstrations (`explore='bc'`), as ``policy(obs) -> action``."""
        bc = ActorCritic(self.obs_dim, self.act_dim, hidden=self.cfg.hidden, cell_size=self.cell_size,
                         goal_input=self.task.goal_input)
        behavioural_cloning(self.demos, bc, BCConfig(seed=self.cfg.seed))
        return bc.policy.frozen_act()

    def pretrain_state_predictor(self) -> None:
        cfg = self.cfg
        seqs = [self._expert_sail_states(d) for d in self.demos]
        goals = [d.desired_goals / d.cell_size for d in self.demos] if cfg.goal_conditioned else None
        self.predictor.fit(seqs, epochs=cfg.predictor_epochs, seed=cfg.seed, contexts=goals)
        self.critic.normalizer.fit(self.expert_critic_inputs)

    def pretrain_policy(self) -> None:
        """Fit the policy mean to the prior mean g(s, f(s)) and its std to sigma (Section 4.5). A `SubgoalPolicy`
        is the prior already once it holds the trained f; only the value network's input statistics are fit."""
        cfg = self.cfg
        if cfg.policy == "subgoal":
            self.ac.policy.predictor.load_state_dict(self.predictor.state_dict())
            self.ac.policy.normalizer.fit(self._explored_obs)
            return
        if cfg.state_space == "full":  # the expert's states are states of this body too
            obs = np.concatenate([d.policy_inputs() for d in self.demos])
            states = np.concatenate([d.states for d in self.demos])
            if cfg.expert != cfg.imitator:
                # A mismatch body (heavier, lighter, disabled) leaves the expert's states at once: the prior
                # must also hold where this body goes on its own.
                obs = np.concatenate([obs, self._explored_obs])
                states = np.concatenate([states, self._explored_states])
        else:  # another body's demonstrations cannot be observed by this policy: use the imitator's own states
            obs, states = self._explored_obs, self._explored_states
        self.ac.policy.normalizer.fit(obs)
        opt = torch.optim.Adam(self.ac.policy.mean.parameters(), lr=cfg.pretrain_lr)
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

    def _fit_policy_to_prior(self, obs: np.ndarray, states: np.ndarray, opt: torch.optim.Optimizer,
                             gen: torch.Generator) -> None:
        """`pretrain_updates` minibatch steps of the policy mean onto the prior mean g(s, f(s)) at these states."""
        obs_t = as_tensor(obs)
        target = self.prior.mean(as_tensor(states), self._goals(obs_t))
        for _ in range(self.cfg.pretrain_updates):
            idx = torch.randint(len(obs_t), (256,), generator=gen)
            loss = (self.ac.policy(obs_t[idx])[0] - target[idx]).pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()

    # ---- one iteration --------------------------------------------------------------------------------------
    def collect(self, rng: np.random.Generator) -> Rollout:
        """`steps_per_iteration` steps of the stochastic policy, starting from a fresh, seeded episode."""
        rollout = collect(self.env, self.ac.policy, self.cfg.steps_per_iteration, rng, self.task.inputs)
        rollout.states = self.task.states_from_inputs(rollout.obs).astype(np.float32)
        rollout.next_states = self.task.states_from_inputs(rollout.next_obs).astype(np.float32)
        return rollout

    def relabel_rewards(self, rollout: Rollout) -> tuple[np.ndarray, float]:
        """Train phi on expert vs imitator states; r = scale * (phi(s') - E_expert[phi]), or with
        `critic_input='transition'` phi on (s, s') pairs."""
        imitator = self.space(rollout.next_states)
        if self.cfg.critic_input == "transition":
            imitator = np.concatenate([self.space(rollout.states), imitator], axis=1)
        expert = self.expert_critic_inputs
        if not self.cfg.use_wasserstein:
            return np.zeros(len(rollout.actions), np.float32), self.critic.wasserstein(expert, imitator)
        w = self.critic.fit(expert, imitator, steps=self.cfg.critic_steps,
                            seed=self.cfg.seed * 100_003 + self.iteration)
        rewards = self.critic.reward(imitator).numpy()
        if self.cfg.absorbing_failures and rollout.failed is not None:
            rewards = absorb_failures(rewards, rollout.failed, self.cfg.ppo.gamma)
        return rewards, w

    @property
    def _learns_inverse(self) -> bool:
        return not self.cfg.controller or self.cfg.finetune_controller

    def update_inverse_dynamics(self, rollout: Rollout, rng: np.random.Generator) -> float | None:
        if not self._learns_inverse:
            return None
        segments = rollout.segments()
        states = [s for s, _ in segments]
        actions = [a for _, a in segments]
        self.inverse.add(*transitions(states, actions, self.space, self.cfg.lookahead))
        return self.inverse.update(self.cfg.inverse_updates, self.cfg.inverse_batch, rng)

    def update_policy(self, rollout: Rollout, rewards: np.ndarray, gen: torch.Generator) -> dict[str, float]:
        cfg = self.cfg
        # once per iteration, after g's update
        prior_mean = self.prior.mean(as_tensor(rollout.states), self._goals(as_tensor(rollout.obs)))
        batch = ppo_batch(self.ac, rollout, rewards, cfg.ppo, prior_mean, self.prior.std(prior_mean))
        return ppo_update(self.ac, self.optimizer, batch, cfg.ppo, gen,
                          update_policy=self.iteration > cfg.value_warmup,
                          progress=progress_remaining(self.iteration, cfg.iterations))

    def prior_policy(self):
        """``policy(obs) -> action``: the mean of the action prior, g(s, f(s)), with no policy network; for the
        cross-morphology task, the controller following the state predictor's subgoals."""
        def act(obs: dict[str, np.ndarray]) -> np.ndarray:
            x = as_tensor(self.task.inputs(obs)[None])
            mean = self.prior.mean(as_tensor(self._state(obs)[None]), self._goals(x))[0].numpy()
            return np.clip(mean.astype(np.float64), -1.0, 1.0)

        return act

    # ---- helpers --------------------------------------------------------------------------------------------
    def evaluate(self, episodes: int | None = None, policy: torch.nn.Module | None = None) -> dict[str, Any]:
        """Episodes (`eval_episodes` by default) of `policy`'s mean action; by default of the deployed policy
        (`PolicyAverage`)."""
        policy = self.deployed.policy if policy is None else policy
        return self.task.evaluate(policy.frozen_act(), episodes or self.cfg.eval_episodes)

    def _expert_sail_states(self, demo: Trajectory) -> np.ndarray:
        """The expert's states in the SAIL space: its whole state (same body) or its goal-space positions."""
        return self.space(demo.states) if self.cfg.state_space == "full" else demo.positions

    def _expert_critic_inputs(self, demo: Trajectory) -> np.ndarray:
        """What phi sees of the expert: its SAIL states, or their consecutive pairs (`critic_input`)."""
        states = self._expert_sail_states(demo)
        return states if self.cfg.critic_input == "state" else np.concatenate([states[:-1], states[1:]], axis=1)

    def _goals(self, inputs: torch.Tensor) -> torch.Tensor | None:
        """The goal (cells) of policy inputs [observation, position/cell, goal/cell], if f is conditioned on it."""
        return self.task.goals_from_inputs(inputs) if self.cfg.goal_conditioned else None

    def _state(self, obs) -> np.ndarray:
        return self.task.state(obs)

    def _iteration_rngs(self) -> tuple[np.random.Generator, torch.Generator]:
        seed = [self.cfg.seed, 2, self.iteration]
        return np.random.default_rng(seed), torch.Generator().manual_seed(
            int(np.random.SeedSequence(seed).generate_state(1)[0]))

    def _explore(self, steps: int, rng: np.random.Generator,
                 behaviour=None) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
        """`behaviour(obs)`, or random actions each held for `explore_hold` steps, in the imitator's task:
        the (states, actions) of each episode piece, and the policy inputs of every step."""
        segments, states, actions, obs_list = [], [], [], []
        obs, _ = self.env.reset(seed=int(rng.integers(2**31)))
        action = rng.uniform(-1, 1, self.act_dim)
        for t in range(steps):
            if behaviour is not None:
                action = behaviour(obs)
            elif t % self.cfg.explore_hold == 0:
                action = rng.uniform(-1, 1, self.act_dim)
            applied = np.clip(action, -1.0, 1.0)
            states.append(self._state(obs))
            obs_list.append(self.task.inputs(obs))
            actions.append(applied if self.cfg.clip_prior else action)  # what g learns from (`clip_prior`)
            obs, _, terminated, truncated, _ = self.env.step(applied)
            if terminated or truncated or t == steps - 1:
                states.append(self._state(obs))
                segments.append((np.array(states), np.array(actions)))
                states, actions = [], []
                if terminated or truncated:
                    obs, _ = self.env.reset()
        return segments, np.array(obs_list)

    def _load_demos(self) -> list[Trajectory]:
        cfg = self.cfg
        return expert_demonstrations(cfg.expert, cfg.imitator, cfg.maze, cfg.demos, cfg.num_demos, cfg.demo_noise,
                                     cfg.seed)

    @contextlib.contextmanager
    def _timed(self, name: str):
        start = time.perf_counter()
        yield
        self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - start

    # ---- checkpoints ----------------------------------------------------------------------------------------
    def _parts(self) -> dict[str, Stateful]:
        return {"actor_critic": self.ac, "optimizer": self.optimizer, "predictor": self.predictor,
                "inverse": self.inverse, "inverse_optimizer": self.inverse.optimizer,
                "inverse_replay": self.inverse.replay, "critic": self.critic,
                "critic_optimizer": self.critic.optimizer,
                **({"policy_average": self.deployed} if self.deployed.averaging else {})}

    def save(self) -> Path:
        return self.run.save_training_state(self.iteration, self._parts(), policy=policy_entry(self.deployed.policy),
                                            iteration=self.iteration, env_steps=self.env_steps,
                                            pretrain_env_steps=self.pretrain_env_steps, timings=self.timings)

    def load(self) -> bool:
        state = self.run.load_training_state(self._parts())
        if state is None:
            return False
        self.iteration, self.env_steps = state["iteration"], state["env_steps"]
        self.pretrain_env_steps = state["pretrain_env_steps"]
        self.timings = dict(state["timings"])
        return True


def _mean(xs: list[bool]) -> float:
    return float(np.mean(xs)) if xs else 0.0


def train(config: SAILConfig, run_dir: str | Path, resume: bool = False, progress: bool = True) -> dict[str, Any]:
    """Run SAIL into `run_dir` (resuming it if asked and possible); returns the last logged metrics."""
    if resume:
        run = Run(run_dir, resume=True)
        config = SAILConfig.from_dict(run.config)
    else:
        run = Run(run_dir, config.resolved().to_dict())
    trainer = SAILTrainer(config, run)
    if not resume:
        run.update_config(trainer.cfg.to_dict())  # e.g. the lookahead chosen from `subgoal_cells`
    try:
        return trainer.train(resume=resume, progress=progress)
    finally:
        run.close()
        trainer.task.close()

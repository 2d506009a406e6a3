"""Plain PPO on an environment's own reward, as a resumable run (no demonstrations, no prior).

The loop behind a body's goal-conditioned controller (`xmorph.controller`) and the dense-reward baseline
(`xmorph.baselines.dense_ppo`): both are xmorph's PPO on a reward the env computes, differing only in the env,
the policy's inputs, how the first policy is made and what an evaluation measures. Each iteration draws its
randomness from (seed, iteration) alone and the run checkpoints every `checkpoint_every` iterations, so a killed
run resumes where it stopped.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import torch
from tqdm.auto import tqdm

from xmorph.errors import XmorphError
from xmorph.rl.policy import policy_entry
from xmorph.runs import Run
from xmorph.rl.ppo import ActorCritic, PPOConfig, ppo_update, progress_remaining
from xmorph.rl.rollout import Rollout, collect, ppo_batch


class EnvRewardConfig(Protocol):
    """The fields the loop reads (`ControllerConfig` and `DensePPOConfig` have them)."""

    seed: int
    steps: int
    steps_per_iteration: int
    min_log_std: float | None
    ppo: PPOConfig
    eval_every: int
    checkpoint_every: int


def fit_inputs_on_random_policy(env, ac: ActorCritic, inputs_of: Callable[[dict], np.ndarray], seed: int) -> None:
    """Normalise the policy's inputs with the statistics of a short run of the untrained policy (2048 steps)."""
    probe = collect(env, ac.policy, 2048, np.random.default_rng([seed, 9]), inputs_of)
    ac.policy.normalizer.fit(probe.obs)


def train_on_env_reward(run: Run, cfg: EnvRewardConfig, env, ac: ActorCritic,
                        inputs_of: Callable[[dict], np.ndarray], *, resume: bool, start: Callable[[], None],
                        evaluate: Callable[[], dict[str, Any]], label: str, postfix: str,
                        rollout_metrics: Callable[[Rollout], dict[str, float]] | None = None,
                        progress: bool = True) -> None:
    """PPO on `env`'s reward for `cfg.steps` steps into `run`.

    `start()` makes the first policy of a fresh run (a warm start, or input normalisation); a resumed run loads
    its checkpoint instead. `evaluate()` runs every `eval_every` iterations and at the end, its values logged
    under eval/; `postfix` names the one shown on the progress bar."""
    if cfg.ppo.average_decay:
        raise XmorphError("ppo.average_decay is for the imitation trainers (SAIL, GAIL, AIRL); PPO on the env's "
                          "reward deploys its last policy")
    optimizer = torch.optim.Adam(ac.parameters(), lr=cfg.ppo.lr)
    iteration, env_steps = 0, 0
    parts = {"actor_critic": ac, "optimizer": optimizer}
    state = run.load_training_state(parts) if resume else None
    if state is not None:
        iteration, env_steps = state["iteration"], state["env_steps"]
    else:
        start()
    total = max(1, cfg.steps // cfg.steps_per_iteration)
    bar = tqdm(total=total, initial=iteration, desc=label, unit="it", disable=not progress)
    while iteration < total:
        iteration += 1
        began = time.perf_counter()
        rng = np.random.default_rng([cfg.seed, 2, iteration])
        gen = torch.Generator().manual_seed(int(np.random.SeedSequence([cfg.seed, 3, iteration]).generate_state(1)[0]))
        rollout = collect(env, ac.policy, cfg.steps_per_iteration, rng, inputs_of)
        stats = ppo_update(ac, optimizer, ppo_batch(ac, rollout, rollout.rewards, cfg.ppo), cfg.ppo, gen,
                           progress=progress_remaining(iteration, total))
        if cfg.min_log_std is not None:  # a floor on the std keeps PPO exploring
            with torch.no_grad():
                ac.policy.log_std.clamp_(min=cfg.min_log_std)
        env_steps += cfg.steps_per_iteration
        metrics = {"env_steps": env_steps, "reward_per_step": float(rollout.rewards.mean()),
                   **(rollout_metrics(rollout) if rollout_metrics else {}),
                   "iteration_seconds": time.perf_counter() - began, **stats}
        if iteration % cfg.eval_every == 0 or iteration == total:
            metrics.update({f"eval/{k}": v for k, v in evaluate().items() if v is not None})
        run.log(iteration, **metrics)
        if iteration % cfg.checkpoint_every == 0 or iteration == total:
            run.save_training_state(iteration, parts, policy=policy_entry(ac.policy), iteration=iteration,
                                    env_steps=env_steps)
        bar.update(1)
        bar.set_postfix(reward=f"{metrics['reward_per_step']:.3f}", **{postfix: metrics.get(f"eval/{postfix}", "-")})
    bar.close()

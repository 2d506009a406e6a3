"""How far one PPO update moves a finished suite cell's policy, and what moves it (nothing is kept).

    python -m benchmarks.ppo_step_probe --cells runs/suite-mismatch-ant-s10b/cells/heavy_ant-sail-s0 \
        runs/suite-mismatch-swimmer-s9/cells/heavy_swimmer-sail-s0 --name ppo_step_probe

Each cell (SAIL, GAIL or AIRL) is copied to a scratch folder and resumed from its last checkpoint; one more
iteration's rollout is collected and its rewards relabelled as the trainer does (critic or discriminator and g
updated). Then the same batch is given to one PPO update under each variant, each from a copy of the policy and
of the optimizer's state (Adam's moments from the cell's last update carry on, as in training): the policy as
the cell ran, without the KL prior, with the prior's pull alone (zero advantages), at a smaller step size, with
one epoch, with larger minibatches, with a KL limit. Reported per variant: the mean of the
per-minibatch approx KL the trainer logs, the exact KL(old || new) over the batch's states afterwards, and the
mean absolute change of the action mean, in action units and in policy stds. For SAIL also how far this
iteration's update of g moved the action prior (KL and mean absolute change of its mean) and the policy's KL
from the prior before the update.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from benchmarks.common import record_start, write_result

VARIANTS: dict[str, dict[str, Any]] = {
    "as_run": {},
    "no_kl_prior": {"kl_coef": 0.0},
    "kl_prior_only": {"zero_advantages": True},
    "lr_1e-4": {"lr": 1e-4},
    "epochs_1": {"epochs": 1},
    "minibatch_512": {"minibatch_size": 512},
    "target_kl_0.02": {"target_kl": 0.02},
}


def _resume(cell: Path, scratch: Path):
    """The cell's trainer, resumed from its last checkpoint in a copy of its folder."""
    from xmorph.baselines.adversarial import AdversarialConfig, AdversarialTrainer
    from xmorph.runs import Run
    from xmorph.sail.trainer import SAILConfig, SAILTrainer

    copy_path = scratch / cell.name
    shutil.copytree(cell, copy_path, ignore=shutil.ignore_patterns("tb"))
    config = yaml.safe_load((copy_path / "config.yaml").read_text())
    run = Run(copy_path, resume=True, tensorboard=False)
    if "method" in config:
        trainer = AdversarialTrainer(AdversarialConfig.from_dict(config), run)
    else:
        trainer = SAILTrainer(SAILConfig.from_dict(config), run)
    if not trainer.load():
        raise SystemExit(f"{cell} has no checkpoint")
    return trainer


def _batch(trainer, iteration: int):
    """One more iteration's rollout and PPO batch, made as the trainer makes them."""
    from xmorph.rl.nets import as_tensor
    from xmorph.rl.ppo import gaussian_kl
    from xmorph.rl.rollout import ppo_batch
    from xmorph.sail.trainer import SAILTrainer

    trainer.iteration = iteration
    if isinstance(trainer, SAILTrainer):
        rng, _ = trainer._iteration_rngs()
        rollout = trainer.collect(rng)
        rewards, _ = trainer.relabel_rewards(rollout)
        states, goals = as_tensor(rollout.states), trainer._goals(as_tensor(rollout.obs))
        before = trainer.prior.mean(states, goals)
        trainer.update_inverse_dynamics(rollout, rng)
        prior_mean = trainer.prior.mean(states, goals)
        std = trainer.prior.std(prior_mean)
        batch = ppo_batch(trainer.ac, rollout, rewards, trainer.cfg.ppo, prior_mean, std)
        with torch.no_grad():
            mean, log_std = trainer.ac.policy(batch.obs)
        # how far g's update of this iteration moved the prior, and how far the policy was from it
        return batch, {"prior_shift_kl": float(gaussian_kl(before, std, prior_mean, std).mean()),
                       "prior_shift_abs": float((prior_mean - before).abs().mean()),
                       "policy_prior_kl_before": float(gaussian_kl(mean, log_std.exp(), prior_mean, std).mean())}
    rng, gen = trainer._iteration_rngs()
    rollout, imitator = trainer.collect(rng)
    trainer.update_discriminator(imitator, gen)
    return ppo_batch(trainer.ac, rollout, trainer.relabel_rewards(imitator, rollout.failed), trainer.cfg.ppo), {}


def _update(trainer, batch, variant: dict[str, Any], seed: int) -> dict[str, float]:
    from xmorph.rl.ppo import gaussian_kl, ppo_update

    ac = copy.deepcopy(trainer.ac)
    ppo = trainer.cfg.ppo
    fields = {k: v for k, v in variant.items() if k != "zero_advantages"}
    cfg = dataclasses.replace(ppo, **fields)
    optimizer = torch.optim.Adam(ac.parameters(), lr=cfg.lr)
    # a deep copy: load_state_dict keeps the saved moment tensors themselves, which the update changes in place
    optimizer.load_state_dict(copy.deepcopy(trainer.optimizer.state_dict()))
    for group in optimizer.param_groups:
        group["lr"] = cfg.lr
    if variant.get("zero_advantages"):
        batch = dataclasses.replace(batch, advantages=torch.zeros_like(batch.advantages))
    with torch.no_grad():
        old_mean, old_log_std = (t.clone() for t in ac.policy(batch.obs))
    stats = ppo_update(ac, optimizer, batch, cfg, torch.Generator().manual_seed(seed))
    with torch.no_grad():
        new_mean, new_log_std = ac.policy(batch.obs)
        kl = gaussian_kl(old_mean, old_log_std.exp(), new_mean, new_log_std.exp()).mean()
        shift = (new_mean - old_mean).abs()
        kl_prior = gaussian_kl(new_mean, new_log_std.exp(), batch.prior_mean, batch.prior_std).mean()
    return {"logged_approx_kl": stats["approx_kl"], "kl_old_new": float(kl), "clip_frac": stats["clip_frac"],
            "epochs_run": stats["ppo_epochs"], "mean_abs_shift": float(shift.mean()),
            "mean_abs_shift_in_stds": float((shift / old_log_std.exp()).mean()),
            "kl_prior_after": float(kl_prior)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cells", nargs="+", required=True, help="finished suite cell folders")
    parser.add_argument("--rollouts", type=int, default=2, help="batches per cell (iterations after the last)")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--name", required=True)
    args = parser.parse_args()
    record_start()
    torch.set_num_threads(1)
    out: dict[str, Any] = {"variants": {k: VARIANTS[k] for k in args.variants}, "cells": {}}
    with tempfile.TemporaryDirectory() as scratch:
        for cell in map(Path, args.cells):
            trainer = _resume(cell, Path(scratch))
            last = trainer.iteration
            rows: dict[str, list[dict[str, float]]] = {v: [] for v in args.variants}
            priors: list[dict[str, float]] = []
            for k in range(args.rollouts):
                batch, prior = _batch(trainer, last + 1 + k)
                priors.append(prior)
                for name in args.variants:
                    rows[name].append(_update(trainer, batch, VARIANTS[name], seed=k))
            out["cells"][cell.name] = {
                "checkpoint_iteration": last, "obs_dim": int(batch.obs.shape[1]),
                "act_dim": int(batch.actions.shape[1]),
                **{key: float(np.mean([p[key] for p in priors])) for key in priors[0]},
                "variants": {name: {key: float(np.mean([r[key] for r in rs])) for key in rs[0]}
                             for name, rs in rows.items()}}
            trainer.task.close()
            print(cell.name, {n: round(v["kl_old_new"], 4) for n, v in out["cells"][cell.name]["variants"].items()},
                  flush=True)
    print(write_result(args.name, out))


if __name__ == "__main__":
    main()

"""How good SAIL's action prior N(g(s, f(s)), sigma^2) is for a body imitating itself, on the demonstrations and
off them: the action error of g given the true next state and given the state predictor's, and of the policy
pre-trained on the prior, on the demonstrations' states; the returns of the prior and of that policy (SAIL's
init); and KL(policy || prior) on the demonstrations' states against the states the init reaches with sigma's
noise, which is what PPO's KL term sees in its first iteration.

    python -m benchmarks.probes.prior_accuracy --demos runs/suite-standard/demos/xmorph/hopper-expert-10-v0 \\
        --body hopper [--episodes 10] [--seed 0] [--set inverse_pretrain_updates=20000 ...]

Writes benchmarks/results/prior_accuracy_<body>.json (or --name).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch

from benchmarks.common import record_start, write_result
from xmorph.config import parse_overrides
from xmorph.rl.nets import as_tensor
from xmorph.rl.ppo import gaussian_kl
from xmorph.rl.rollout import collect
from xmorph.sail.algorithm import SAIL


def measure(body: str, demos: str, seed: int, episodes: int, overrides: dict) -> dict:
    trainer = SAIL({"expert": body, "imitator": body, "maze": None, "demos": demos, "seed": seed, "torch_threads": 1,
                    **overrides})
    with tempfile.TemporaryDirectory() as tmp:
        trainer.build(Path(tmp) / "run")
        trainer.pretrain_state_predictor()
        trainer.pretrain_inverse_dynamics()
        trainer.pretrain_policy()
        states = np.concatenate([d.states[:-1] for d in trainer.demos])
        next_states = np.concatenate([d.states[1:] for d in trainer.demos])
        actions = np.concatenate([d.actions for d in trainer.demos])
        obs = np.concatenate([d.policy_inputs()[:-1] for d in trainer.demos])
        with torch.no_grad():
            s = as_tensor(states)
            given_next = trainer.inverse(s, as_tensor(next_states)).clamp(-1, 1).numpy()
            prior = trainer.prior.mean(s).numpy()
            policy = trainer.ac.policy(as_tensor(obs))[0].clamp(-1, 1).numpy()
            predicted = trainer.predictor(trainer.space(s)).numpy()
        rollout = collect(trainer.collect_envs, trainer.ac.policy, 4096, np.random.default_rng(seed),
                          trainer.task.inputs)

        def kl(observations: np.ndarray) -> float:
            with torch.no_grad():
                o = as_tensor(observations)
                mean, log_std = trainer.ac.policy(o)
                p = trainer.prior.mean(as_tensor(trainer.task.states_from_inputs(observations)))
                return float(gaussian_kl(mean, log_std.exp(), p, trainer.prior.std(p)).mean())

        result = {
            "seed": seed,
            "action_spread": float(np.abs(actions - actions.mean(0)).mean()),
            "error_g_true_next": float(np.abs(given_next - actions).mean()),
            "error_prior": float(np.abs(prior - actions).mean()),
            "error_init_policy": float(np.abs(policy - actions).mean()),
            "state_predictor_error_per_step_change": float(np.linalg.norm(predicted - next_states, axis=1).mean()
                                                           / np.linalg.norm(next_states - states, axis=1).mean()),
            "kl_on_demonstrations": kl(obs),
            "kl_on_init_rollout": kl(rollout.obs),
            "init": trainer.evaluate(episodes=episodes, policy=trainer.ac.policy),
            "prior": trainer.task.evaluate(trainer.prior_policy(), episodes),
        }
        trainer.task.close()
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--demos", required=True, help="the expert's Minari dataset (folder)")
    parser.add_argument("--body", required=True)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    parser.add_argument("--name", default=None)
    args = parser.parse_args()
    record_start()
    torch.set_num_threads(1)
    result = measure(args.body, args.demos, args.seed, args.episodes, parse_overrides(args.set))
    print({k: v for k, v in result.items() if not isinstance(v, dict)},
          "init", result["init"]["mean_return"], "prior", result["prior"]["mean_return"])
    write_result(args.name or f"prior_accuracy_{args.body}", {"body": args.body, "demos": args.demos, **result})


if __name__ == "__main__":
    main()

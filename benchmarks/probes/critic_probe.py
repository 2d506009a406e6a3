"""What a finished SAIL cell's Wasserstein critic looks at, from its final checkpoint.

    python -m benchmarks.probes.critic_probe --suite runs/suite-mismatch-ant --imitator heavy_ant \
        --demos runs/suite-mismatch-ant/demos/xmorph/ant-expert-v0 --expert ant --methods sail \
        --split 27 --name critic_probe_heavy_ant_contact_forces

For each listed method's final policy in the same suite (`--methods`), `--episodes` seeded episodes on the
imitator; their states are scored by the SAIL cell's critic: its Wasserstein estimate against the expert's
states (lower is nearer the expert), and, with `--split K`, the share of the critic's squared input gradient
(in its normalised coordinates) on the entries from K on, with their spread relative to the expert's. Also the
largest |normalised input| of each policy on its own episodes.

The cell's critic was trained against that cell's own states, so it separates them from the expert's best and
is no fair judge between methods. `--fresh-critic STEPS` adds one that is: for each method (and for the
expert's own other demonstrations, the floor that finite samples leave) a new critic is trained for STEPS on
a quarter of the expert's demonstrations against half of that method's episodes, and its Wasserstein estimate
is read on another quarter against the other half, so a critic that memorised its samples gains nothing; with
the per-entry 1-D Wasserstein distances in the expert's normalised coordinates, which need no critic at all.
A method entry `NAME=PATH` takes a run folder (its latest checkpoint) or a checkpoint file from anywhere
(another suite, a SAIL cell's `checkpoints/pretrained.pt`), a plain `NAME` the suite's `IMITATOR-NAME-sSEED`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from benchmarks.common import record_start, write_result


def _episodes(task, policy, episodes: int) -> tuple[list[np.ndarray], float]:
    """Each episode's observations from its reset on, and the mean return."""
    runs, returns = [], []
    for k in range(episodes):
        obs, _ = task.eval_env.reset(seed=10_000 + k)
        seen, total, done = [obs], 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = task.eval_env.step(policy(obs))
            seen.append(obs)
            total, done = total + float(reward), terminated or truncated
        runs.append(np.array(seen))
        returns.append(total)
    return runs, float(np.mean(returns))


def critic_inputs(episodes: list[np.ndarray], state_dim: int, transition: bool) -> np.ndarray:
    """What the critic scores of whole episodes (observations from the reset on): the next states s', or with a
    transition critic (`SAILConfig.critic_input`) the pairs (s, s') within each episode."""
    states = [e[:, :state_dim] for e in episodes]
    if transition:
        return np.concatenate([np.concatenate([s[:-1], s[1:]], axis=1) for s in states])
    return np.concatenate([s[1:] for s in states])


def fresh_wasserstein(expert: tuple[np.ndarray, np.ndarray], states: tuple[np.ndarray, np.ndarray], steps: int,
                      seed: int) -> float:
    """A new critic, normalised on the expert's training states as SAIL's is, trained for `steps` on the first
    (expert, states) pair; its Wasserstein estimate on the second, held-out pair."""
    from xmorph.sail.critic import WassersteinCritic

    expert, states = [[np.asarray(x, np.float32) for x in pair] for pair in (expert, states)]
    torch.manual_seed(seed)
    critic = WassersteinCritic(expert[0].shape[1])
    critic.normalizer.fit(expert[0])
    critic.fit(expert[0], states[0], steps=steps, seed=seed)
    return critic.wasserstein(torch.as_tensor(expert[1]), torch.as_tensor(states[1]))


def entry_wasserstein(expert: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Exact 1-D Wasserstein-1 distance of each entry, in units of the expert's std (quantile matching)."""
    q = np.linspace(0.0, 1.0, 1001)
    std = np.maximum(expert.std(0), 1e-2)
    return np.abs(np.quantile(expert, q, axis=0) - np.quantile(states, q, axis=0)).mean(0) / std


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", required=True)
    parser.add_argument("--imitator", required=True)
    parser.add_argument("--expert", required=True)
    parser.add_argument("--demos", required=True)
    parser.add_argument("--methods", nargs="+", default=["sail"])
    parser.add_argument("--seed", type=int, default=0, help="the SAIL cell's seed, and the fresh critics'")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--split", type=int, default=None)
    parser.add_argument("--fresh-critic", type=int, default=None, metavar="STEPS",
                        help="also train a new critic per method for STEPS and read it on held-out episodes")
    parser.add_argument("--name", required=True)
    args = parser.parse_args()
    record_start()
    torch.set_num_threads(1)
    from xmorph.demos import load_demos
    from xmorph.rl.policy import load_policy, load_policy_module
    from xmorph.sail.critic import WassersteinCritic
    from xmorph.tasks import GymTask

    cells = f"{args.suite}/cells"
    sail_cell = Path(f"{cells}/{args.imitator}-sail-s{args.seed}")
    blob = torch.load(sail_cell / "checkpoints" / "latest.pt", weights_only=False)
    dim = blob["critic"]["normalizer.mean"].shape[0]
    transition = yaml.safe_load((sail_cell / "config.yaml").read_text()).get("critic_input") == "transition"
    if transition and args.split is not None:
        raise SystemExit("--split reads a state critic's entries; this cell's critic scores (s, s') pairs")
    state_dim = dim // 2 if transition else dim
    critic = WassersteinCritic(dim)
    critic.load_state_dict(blob["critic"])
    # the critic's states: the first `state_dim` observation entries (the whole observation for 105-d states)
    demos = [d.observations for d in load_demos(args.demos, expert=args.expert, flat=True)]
    expert = critic_inputs(demos, state_dim, transition)
    # the fresh critics' expert quarters (train, held out), and two more for the floor
    quarters = [critic_inputs(demos[k::4], state_dim, transition) for k in range(4)]
    expert_halves = (quarters[0], quarters[1])
    expert_t = torch.as_tensor(expert, dtype=torch.float32)
    task = GymTask(args.imitator)
    out: dict[str, Any] = {}
    if args.fresh_critic:
        # the floor: the expert's other demonstrations in the place of a method's episodes
        out["expert_held_out"] = {"fresh_critic_wasserstein": fresh_wasserstein(
            expert_halves, (quarters[2], quarters[3]), args.fresh_critic, args.seed),
            "entry_wasserstein_mean": float(entry_wasserstein(np.concatenate(quarters[:2]),
                                                              np.concatenate(quarters[2:])).mean())}
        print("expert_held_out", out["expert_held_out"])
    for entry in args.methods:
        method, _, run = entry.partition("=")
        run = run or f"{cells}/{args.imitator}-{method}-s{args.seed}"
        episodes, mean_return = _episodes(task, load_policy(run), args.episodes)
        obs = np.concatenate([e[1:] for e in episodes])  # the states the policy reached
        inputs = critic_inputs(episodes, state_dim, transition)
        states = torch.as_tensor(inputs, dtype=torch.float32)
        states.requires_grad_(True)
        grad, = torch.autograd.grad(critic(states).sum(), states)
        grad2 = (grad * critic.normalizer.std).pow(2).mean(0).numpy()
        module = load_policy_module(run if Path(run).is_file() else f"{run}/checkpoints/latest.pt")
        z = (obs - module.normalizer.mean.numpy()) / module.normalizer.std.numpy()
        row = {"mean_return": mean_return, "steps": int(len(obs)),
               "wasserstein_to_expert": critic.wasserstein(expert_t, states.detach()),
               "max_abs_normalised_policy_input": float(np.abs(z).max())}
        if args.fresh_critic:
            # training and held-out episodes: every other one
            halves = tuple(critic_inputs(h, state_dim, transition) for h in (episodes[0::2], episodes[1::2]))
            row["fresh_critic_wasserstein"] = fresh_wasserstein(expert_halves, halves, args.fresh_critic, args.seed)
            per_entry = entry_wasserstein(expert, inputs)
            row.update(entry_wasserstein_mean=float(per_entry.mean()), entry_wasserstein=per_entry.round(3).tolist())
        row["run"] = run
        if args.split is not None:
            spread = obs[:, args.split:dim].std(0)
            expert_spread = expert[:, args.split:].std(0)
            moving = expert_spread > 1e-6
            row.update(gradient_share_from_split=float(grad2[args.split:].sum() / grad2.sum()),
                       entries_from_split=int(dim - args.split),
                       median_spread_ratio_from_split=float(np.median(spread[moving] / expert_spread[moving])))
        out[method] = row
        print(method, {k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()})
    task.close()
    path = write_result(args.name, {"suite_folder": args.suite, "imitator": args.imitator, "critic_dim": dim,
                                    "critic_input": "transition" if transition else "state",
                                    "episodes": args.episodes, "fresh_critic_steps": args.fresh_critic,
                                    "methods": out})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""Collection against the bare environment, for this checkout and an earlier commit, in one run.

    python -m benchmarks.collect_rate [--against REV] [--rounds 3] [--steps 4096] [--envs 1 2 3] [--name NAME]

What `xmorph train --expert point --imitator ant` collects with: the ant in the U-maze under the SubgoalPolicy
(the shipped controller steered at f's subgoals, f trained as the default run trains it). Each round measures,
in one process, the bare environment's step rate under random actions, the per-step cost of the policy mean
alone, and `collect`'s step rate with each number of envs in `--envs` (`num_envs`: blocks of the steps in
parallel threads), beside the body's physics alone in as many threads (`physics_rate`: the ceiling of
threading on this machine), and the Python of a collection step (`python_us_per_step`: collection with MuJoCo's
step made a no-op). With `--against REV` the same measurement runs on REV's code (a temporary git
worktree, imported in a child process; `--envs` above 1 needs a REV whose `collect` takes a list of envs),
alternating with this checkout's round by round so that both see the same machine load; the result has the
medians of each and their ratios. Writes benchmarks/results/NAME.json (collect_rate.json).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import ROOT, checkout, physics_rate, record_start, write_result


def default_run_collection(seed: int = 0):
    """What the default run collects with, in this process's xmorph (one torch thread): its trainer (the env is
    `trainer.env`, the inputs `trainer.task.inputs`) and its policy, the state predictor pre-trained."""
    import torch

    from xmorph.sail.algorithm import SAIL

    torch.set_num_threads(1)
    trainer = SAIL(expert="point", imitator="ant", maze="umaze", seed=seed)  # the cross_body preset
    with tempfile.TemporaryDirectory() as tmp:
        trainer.build(Path(tmp) / "run")
        trainer.pretrain_state_predictor()
    policy = trainer.ac.policy
    policy.predictor.load_state_dict(trainer.predictor.state_dict())
    return trainer, policy


def measure(steps: int, seed: int = 0, envs: tuple[int, ...] = (1,)) -> dict[str, float]:
    """One round in this process's xmorph: bare env, policy mean per step, collection (steps/s, us/step) in one
    env and, for each n > 1 in `envs`, in n envs at once."""
    import gymnasium as gym
    import numpy as np

    from xmorph.rl.rollout import collect

    trainer, policy = default_run_collection(seed)
    env, inputs_of = trainer.env, trainer.task.inputs
    rng = np.random.default_rng(seed)

    env.reset(seed=seed)
    start = time.perf_counter()
    for a in rng.uniform(-1.0, 1.0, (steps, trainer.task.act_dim)):
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    bare = steps / (time.perf_counter() - start)

    rollout = collect(env, policy, steps, rng, inputs_of)
    start = time.perf_counter()
    collect(env, policy, steps, rng, inputs_of)
    collect_rate = steps / (time.perf_counter() - start)

    mean_of = policy.numpy_mean()
    start = time.perf_counter()
    for x in rollout.obs.astype(np.float64):
        mean_of(x)
    mean_us = 1e6 * (time.perf_counter() - start) / steps
    out = {"bare_steps_per_second": bare, "collect_steps_per_second": collect_rate,
           "collect_fraction_of_bare": collect_rate / bare, "policy_mean_us": mean_us}
    copies = [env] + [gym.make(env.spec) for _ in range(max(envs) - 1)]
    for n in (n for n in envs if n > 1):
        collect(copies[:n], policy, steps, rng, inputs_of)  # warm-up, as for one env
        start = time.perf_counter()
        collect(copies[:n], policy, steps, rng, inputs_of)
        rate = steps / (time.perf_counter() - start)
        out.update({f"collect_steps_per_second_{n}_envs": rate, f"collect_fraction_of_bare_{n}_envs": rate / bare})
    for n in sorted({1, *envs}):
        out[f"physics_steps_per_second_{n}_threads"] = physics_rate(env, steps, n, rng)
    out["python_us_per_step"] = _python_per_step(env, policy, steps, rng, inputs_of)
    return out


def _python_per_step(env, policy, steps: int, rng, inputs_of) -> float:
    """Microseconds a step of `collect` takes in one env with MuJoCo's step made a no-op: what collection costs
    beyond the physics (the body stands still, and the time limit still ends its episodes)."""
    import mujoco

    from xmorph.rl.rollout import collect

    mj_step = mujoco.mj_step
    mujoco.mj_step = lambda *args, **kwargs: None  # the body envs call it through the module, at each step
    try:
        start = time.perf_counter()
        collect(env, policy, steps, rng, inputs_of)
        return 1e6 * (time.perf_counter() - start) / steps
    finally:
        mujoco.mj_step = mj_step


def _child_round(tree: Path, steps: int, envs: tuple[int, ...] = (1,)) -> dict[str, float]:
    """`measure` on the code in `tree` (its xmorph first on the path), in a fresh process."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    # this file by its path, so that `tree` alone provides xmorph (and benchmarks.common)
    code = ("import importlib.util, json; "
            f"spec = importlib.util.spec_from_file_location('collect_rate', {str(Path(__file__).resolve())!r}); "
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); "
            f"print(json.dumps(m.measure({steps}, envs={tuple(envs)!r})))")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tree, capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _medians(rounds: list[dict[str, float]]) -> dict[str, float]:
    return {k: statistics.median(r[k] for r in rounds) for k in rounds[0]}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--against", default=None, help="an earlier commit to measure beside this checkout")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=4096)
    parser.add_argument("--envs", type=int, nargs="+", default=[1], help="numbers of envs to collect in")
    parser.add_argument("--name", default="collect_rate", help="the result file's name")
    args = parser.parse_args()
    record_start()
    ours: list[dict] = []
    theirs: list[dict] = []
    with checkout(args.against) if args.against else contextlib.nullcontext() as tree:
        for r in range(args.rounds):
            if args.against:
                theirs.append(_child_round(tree, args.steps, tuple(args.envs)))
                print(f"round {r} {args.against}: {theirs[-1]}", flush=True)
            ours.append(_child_round(ROOT, args.steps, tuple(args.envs)))
            print(f"round {r} this checkout: {ours[-1]}", flush=True)
    result = {"steps": args.steps, "envs": args.envs, "rounds": {"this_checkout": ours, **({args.against: theirs} if theirs else {})},
              "median": _medians(ours)}
    if theirs:
        before = _medians(theirs)
        result["median_against"] = before
        result["against"] = args.against
        result["policy_mean_speedup"] = before["policy_mean_us"] / result["median"]["policy_mean_us"]
        result["python_per_step_speedup"] = before["python_us_per_step"] / result["median"]["python_us_per_step"]
        result["collect_speedup"] = result["median"]["collect_steps_per_second"] / before["collect_steps_per_second"]
        for n in (n for n in args.envs if n > 1):
            key = f"collect_steps_per_second_{n}_envs"
            result[f"collect_speedup_{n}_envs"] = result["median"][key] / before[key]
    path = write_result(args.name, result)
    m = result["median"]
    print(f"this checkout: bare {m['bare_steps_per_second']:.0f} steps/s, collect {m['collect_steps_per_second']:.0f} "
          f"({m['collect_fraction_of_bare']:.0%}), policy mean {m['policy_mean_us']:.0f} us, a step's Python "
          f"{m['python_us_per_step']:.0f} us")
    for n in (n for n in args.envs if n > 1):
        print(f"  in {n} envs: collect {m[f'collect_steps_per_second_{n}_envs']:.0f} steps/s "
              f"({m[f'collect_fraction_of_bare_{n}_envs']:.2f}x bare); physics alone in {n} threads "
              f"{m[f'physics_steps_per_second_{n}_threads']:.0f} steps/s "
              f"({m[f'physics_steps_per_second_{n}_threads'] / m['bare_steps_per_second']:.2f}x bare)")
    if theirs:
        print(f"{args.against}: collect {before['collect_fraction_of_bare']:.0%} of bare, policy mean "
              f"{before['policy_mean_us']:.0f} us, a step's Python {before['python_us_per_step']:.0f} us; speedup: "
              f"policy mean {result['policy_mean_speedup']:.2f}x, a step's Python "
              f"{result['python_per_step_speedup']:.2f}x, "
              f"collect {result['collect_speedup']:.2f}x")
        for n in (n for n in args.envs if n > 1):
            print(f"  in {n} envs: {args.against} {before[f'collect_fraction_of_bare_{n}_envs']:.2f}x bare; "
                  f"speedup {result[f'collect_speedup_{n}_envs']:.2f}x")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

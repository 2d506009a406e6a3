"""Why SAIL's RL stage loses the heavy swimmer's good init: short SAIL runs with one knob changed each, summarised.

    python -m benchmarks.sail_swimmer_probe run NAME ITERATIONS '{"field": value, "ppo": {"lr": 1e-4}}'
        [--imitator heavy_swimmer] [--demos DATASET] [--env-reward]
    python -m benchmarks.sail_swimmer_probe summary [RUN ...]   # -> benchmarks/results/sail_swimmer_probe.json

`run` trains SAIL (swimmer expert -> imitator, seed 0, one torch thread) into runs/probe/NAME with the
SAILConfig fields given as JSON; `--env-reward` replaces the Wasserstein reward by the task's own reward (a check
of the PPO stage alone). `summary` collects, per run folder, the fields that differ from SAILConfig's defaults,
the init return, the evaluation curve, and the Wasserstein estimate, approx KL and clip fraction of every
iteration.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks.common import record_start, write_result

ROOT = Path("runs/probe")
DEMOS = "runs/suite-mismatch-swimmer-s9/demos/xmorph/swimmer-expert-v0"  # mismatch_swimmer.json's suite run


def run(name: str, iterations: int, fields: dict, imitator: str, demos: str, env_reward: bool) -> None:
    import torch

    from xmorph.sail import trainer as sail
    from xmorph.rl.ppo import PPOConfig

    torch.set_num_threads(1)
    ppo = PPOConfig(**fields.pop("ppo", {}))
    cfg = sail.SAILConfig(expert="swimmer", imitator=imitator, maze=None, demos=demos, seed=0,
                          iterations=iterations, torch_threads=1, ppo=ppo, **fields)
    if env_reward:
        class EnvReward(sail.SAILTrainer):
            def relabel_rewards(self, rollout):
                return rollout.rewards.astype(np.float32), 0.0

        sail.SAILTrainer = EnvReward  # train() builds its trainer from the module attribute
    sail.train(cfg, ROOT / name, progress=False)
    (ROOT / name / "probe.json").write_text(json.dumps({"env_reward": env_reward}) + "\n")


def summary(folders: list[Path]) -> list[dict]:
    import yaml

    from xmorph.sail.trainer import SAILConfig

    defaults = SAILConfig().to_dict()
    out = []
    for folder in folders:
        if not (folder / "metrics.jsonl").is_file():
            continue
        config = yaml.safe_load((folder / "config.yaml").read_text())
        changed = {k: v for k, v in config.items() if k != "ppo" and defaults.get(k) != v
                   and k not in ("expert", "imitator", "maze", "demos", "state_space", "goal_conditioned",
                                 "policy", "torch_threads", "iterations")}
        changed.update({f"ppo.{k}": v for k, v in config["ppo"].items() if defaults["ppo"].get(k) != v})
        rows = [json.loads(line) for line in (folder / "metrics.jsonl").read_text().splitlines()]
        probe = json.loads((folder / "probe.json").read_text()) if (folder / "probe.json").is_file() else {}
        out.append({"run": folder.name, "imitator": config["imitator"], "changed": changed,
                    "reward": "the task's own (PPO check)" if probe.get("env_reward") else "Wasserstein (SAIL)",
                    **({"variant": probe["variant"]} if "variant" in probe else {}),
                    "init_return": rows[0].get("init/mean_return"),
                    "eval": [[r["step"], r["eval/mean_return"]] for r in rows if "eval/mean_return" in r],
                    "wasserstein": [r.get("wasserstein") for r in rows[1:]],
                    "approx_kl": [r["approx_kl"] for r in rows[1:]],
                    "clip_frac": [r["clip_frac"] for r in rows[1:]]})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("name")
    r.add_argument("iterations", type=int)
    r.add_argument("fields", nargs="?", default="{}")
    r.add_argument("--imitator", default="heavy_swimmer")
    r.add_argument("--demos", default=DEMOS)
    r.add_argument("--env-reward", action="store_true")
    s = sub.add_parser("summary")
    s.add_argument("runs", nargs="*", type=Path)
    s.add_argument("--note", default="")
    args = parser.parse_args()
    if args.command == "run":
        run(args.name, args.iterations, json.loads(args.fields), args.imitator, args.demos, args.env_reward)
        return
    record_start()
    folders = args.runs or sorted(p for p in ROOT.iterdir() if p.is_dir())
    path = write_result("sail_swimmer_probe", {"note": args.note, "runs": summary(folders)})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

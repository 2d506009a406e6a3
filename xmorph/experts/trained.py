"""Trained experts for a body's standard Gymnasium task (Ant-v5, Swimmer-v5, ...), by Stable-Baselines3.

The dynamics-mismatch suite imitates experts of the standard bodies; their demonstrations are rolled out from
a trained policy. SB3 is well kept, supports gymnasium 1.x and brings SAC (the sample-efficient choice for the
ant) and PPO; an expert is trained once, committed (`experts/<body>/expert.zip` beside `expert.json` with its
measured return and the command that made it), and demonstrations are regenerated from it in a minute.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from xmorph.errors import XmorphError

ALGORITHMS = ("sac", "ppo")


def _algorithm(name: str):
    import stable_baselines3 as sb3

    if name not in ALGORITHMS:
        raise XmorphError(f"expert algorithm must be one of {ALGORITHMS}, got {name!r}")
    return {"sac": sb3.SAC, "ppo": sb3.PPO}[name]


def train_expert(body: str, algorithm: str = "sac", steps: int = 1_000_000, seed: int = 0,
                 out: str | Path | None = None, episodes: int = 20, threads: int | None = None,
                 **algorithm_kwargs: Any) -> dict[str, Any]:
    """Train `algorithm` on the body's standard task for `steps` env steps; save expert.zip and expert.json
    (return over `episodes` evaluation episodes, the settings) to `out` (default experts/<body>)."""
    import torch

    from xmorph.registration import make_task_env

    if threads:
        torch.set_num_threads(threads)
    env = make_task_env(body)
    cls = _algorithm(algorithm)
    model = cls("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **algorithm_kwargs)
    start = time.perf_counter()
    model.learn(total_timesteps=steps, progress_bar=False, callback=_progress(steps, f"{algorithm} {body}"))
    seconds = time.perf_counter() - start
    out = Path(out or Path("experts") / body)
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "expert.zip", exclude=["replay_buffer"])
    score = _evaluate(lambda obs: model.predict(np.asarray(obs), deterministic=True)[0], body, episodes)
    info = {"body": body, "task": env.spec.id, "algorithm": algorithm, "steps": steps, "seed": seed,
            "algorithm_kwargs": algorithm_kwargs, "train_seconds": seconds, "evaluation": score,
            "made_by": f"xmorph expert train --morphology {body} --algo {algorithm} --steps {steps} --seed {seed}"
                       + "".join(f" --hyper {k}={v}" for k, v in algorithm_kwargs.items())}
    (out / "expert.json").write_text(json.dumps(info, indent=2) + "\n")
    env.close()
    return info


def _progress(steps: int, label: str):
    """A tqdm bar over env steps (SB3's own bar needs `rich`, which xmorph does not depend on)."""
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=steps, desc=label, unit="step", mininterval=2.0)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return Progress()


def load_expert_policy(path: str | Path):
    """``policy(obs) -> action``: the deterministic action of a saved SB3 expert (.zip)."""
    path = Path(path)
    if not path.is_file():
        raise XmorphError(f"no expert at {path}")
    try:
        info = json.loads((path.parent / "expert.json").read_text())
        cls = _algorithm(info["algorithm"])
    except (OSError, KeyError, ValueError):
        raise XmorphError(f"{path}: no expert.json beside it saying which algorithm trained it") from None
    model = cls.load(path, device="cpu")
    return lambda obs: model.predict(np.asarray(obs), deterministic=True)[0]


def evaluate_expert(path: str | Path, body: str, episodes: int = 20, seed: int = 10_000) -> dict[str, float]:
    """Return of a saved expert on `body`'s standard task (the expert's own body, or a mismatched one)."""
    return _evaluate(load_expert_policy(path), body, episodes, seed)


def _evaluate(policy, body: str, episodes: int, seed: int = 10_000) -> dict[str, float]:
    from xmorph.tasks import GymTask

    task = GymTask(body)
    try:
        return task.evaluate(policy, episodes, seed=seed)
    finally:
        task.close()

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
import torch
from tqdm.auto import tqdm

from xmorph.errors import XmorphError
from xmorph.registration import make_task_env
from xmorph.tasks import GymTask

ALGORITHMS = ("sac", "ppo")
OBS_NORMALIZATION = "obs_normalization.npz"
"""Beside expert.zip when the expert was trained on normalised observations (SB3's VecNormalize): the running
mean and variance it acts on, applied by `load_expert_policy`."""


def _algorithm(name: str):
    import stable_baselines3 as sb3

    if name not in ALGORITHMS:
        raise XmorphError(f"expert algorithm must be one of {ALGORITHMS}, got {name!r}")
    return {"sac": sb3.SAC, "ppo": sb3.PPO}[name]


def train_expert(body: str, algorithm: str = "sac", steps: int = 1_000_000, seed: int = 0,
                 out: str | Path | None = None, episodes: int = 20, threads: int | None = None,
                 checkpoint_every: int = 50_000, resume: bool = False, normalize_observations: bool = False,
                 init_from: str | Path | None = None, normalize_rewards: bool = False,
                 **algorithm_kwargs: Any) -> dict[str, Any]:
    """Train `algorithm` on the body's standard task for `steps` env steps; save expert.zip and expert.json
    (return over `episodes` evaluation episodes, the settings) to `out` (default experts/<body>).

    `normalize_observations` trains through SB3's VecNormalize (observations only, as RL Zoo's PPO does for the
    MuJoCo tasks): the swimmer's joint velocities are an order of magnitude larger than its angles, and PPO
    without it stalls far below the paper's expert. Its statistics are saved as obs_normalization.npz beside
    expert.zip, so the expert acts on the raw observations of any body like one without. `normalize_rewards`
    scales the rewards PPO learns from by a running estimate of the return's spread (VecNormalize's norm_reward,
    as RL Zoo's MuJoCo settings do); it concerns training only, so nothing of it is saved with the expert.

    Every `checkpoint_every` steps the model (and SAC's replay buffer) is written to `out`/training/, so a killed
    run continues from there with `resume=True` (same body, algorithm, seed and keywords, checked) instead of
    starting over. SB3 does not restore its random generators' state, so a resumed run is not bit-identical to
    an uninterrupted one.

    `init_from` (an expert.zip of the same body and algorithm) continues training a finished expert whose
    checkpoint is gone: its weights, optimisers and step count are loaded, and an off-policy algorithm first
    refills its empty replay buffer for its usual `learning_starts` steps before it updates again."""


    if threads:
        torch.set_num_threads(threads)
    out = Path(out or Path("experts") / body)
    training = out / "training"
    settings = {"body": body, "algorithm": algorithm, "steps": steps, "seed": seed,
                "algorithm_kwargs": algorithm_kwargs, "normalize_observations": normalize_observations,
                **({"init_from": str(init_from)} if init_from else {}),
                **({"normalize_rewards": True} if normalize_rewards else {})}
    env = make_task_env(body)
    task_id = env.spec.id
    if normalize_observations or normalize_rewards:
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        raw = env
        env = VecNormalize(DummyVecEnv([lambda: raw]), norm_obs=normalize_observations, norm_reward=normalize_rewards,
                           gamma=algorithm_kwargs.get("gamma", 0.99))
    cls = _algorithm(algorithm)
    if resume and (training / "model.zip").is_file():
        saved = json.loads((training / "state.json").read_text())
        saved.setdefault("normalize_observations", False)  # checkpoints from before the option
        if any(saved.get(k) != v for k, v in settings.items() if k != "steps"):  # more steps may be asked for
            raise XmorphError(f"{training} holds a run with other settings {saved}; pick another --out")
        if normalize_observations:
            _load_obs_normalization(env, training / OBS_NORMALIZATION)
        model = cls.load(training / "model.zip", env=env, device="cpu")
        if (training / "replay_buffer.pkl").is_file():
            model.load_replay_buffer(training / "replay_buffer.pkl")
        elapsed = saved["train_seconds"]
        print(f"resuming {training} at {model.num_timesteps} of {steps} steps")
    else:
        if (training / "model.zip").is_file():
            raise XmorphError(f"{training} holds a half-trained expert: continue it with `xmorph expert train "
                              f"--resume {out}`, or pick another --out")
        if init_from:
            model, elapsed = _continue_expert(Path(init_from), cls, env, settings)
        else:
            model = cls("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **_sb3_kwargs(algorithm_kwargs))
            elapsed = 0.0
    start = time.perf_counter()
    checkpoint = _checkpoint(training, settings, checkpoint_every, lambda: elapsed + time.perf_counter() - start)
    model.learn(total_timesteps=max(steps - model.num_timesteps, 0), progress_bar=False,
                reset_num_timesteps=False,
                callback=[_progress(steps, f"{algorithm} {body}", model.num_timesteps), checkpoint])
    seconds = elapsed + time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "expert.zip", exclude=["replay_buffer"])
    if normalize_observations:
        _save_obs_normalization(env, out / OBS_NORMALIZATION)
    else:
        (out / OBS_NORMALIZATION).unlink(missing_ok=True)  # a stale one would be applied to the new expert
    info = {"body": body, "task": task_id, "algorithm": algorithm, "steps": steps, "seed": seed,
            "algorithm_kwargs": algorithm_kwargs, "normalize_observations": normalize_observations,
            **({"init_from": str(init_from)} if init_from else {}),
            **({"normalize_rewards": True} if normalize_rewards else {}), "train_seconds": seconds, "evaluation": None,
            "made_by": f"xmorph expert train --morphology {body} --algo {algorithm} --steps {steps} --seed {seed}"
                       + (" --normalize-observations" if normalize_observations else "")
                       + (" --normalize-rewards" if normalize_rewards else "")
                       + (f" --init-from {init_from}" if init_from else "")
                       + "".join(f" --set {k}={v}" for k, v in algorithm_kwargs.items())}
    (out / "expert.json").write_text(json.dumps(info, indent=2) + "\n")  # load_expert_policy reads it
    info["evaluation"] = _evaluate(load_expert_policy(out / "expert.zip"), body, episodes)  # as users will load it
    (out / "expert.json").write_text(json.dumps(info, indent=2) + "\n")
    env.close()
    return info


ACTIVATIONS = {"relu": torch.nn.ReLU, "tanh": torch.nn.Tanh, "elu": torch.nn.ELU}
"""`policy_kwargs.activation_fn` by name, as a YAML value (``--set policy_kwargs={activation_fn: relu}``) gives it."""


def _sb3_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """The SB3 keywords of `kwargs`, an activation named by a string replaced by its torch class."""
    policy = dict(kwargs.get("policy_kwargs") or {})
    name = policy.get("activation_fn")
    if isinstance(name, str):
        if name not in ACTIVATIONS:
            raise XmorphError(f"policy_kwargs.activation_fn {name!r}: one of {', '.join(ACTIVATIONS)}")
        policy["activation_fn"] = ACTIVATIONS[name]
    return {**kwargs, **({"policy_kwargs": policy} if policy else {})}


def resume_settings(out: str | Path) -> dict[str, Any]:
    """The settings of the expert run checkpointed in `out`/training/ (to resume it with `train_expert`)."""
    state = Path(out) / "training" / "state.json"
    if not (Path(out) / "training" / "model.zip").is_file() or not state.is_file():
        raise XmorphError(f"{out} holds no expert run to resume (no training/model.zip and state.json)")
    saved = json.loads(state.read_text())
    saved.setdefault("normalize_observations", False)  # checkpoints from before the option
    return saved


def _continue_expert(path: Path, cls, env, settings: dict[str, Any]):
    """The model of a finished expert, to train on (`init_from`), and the seconds already spent on it."""
    try:
        info = json.loads((path.parent / "expert.json").read_text())
    except (OSError, ValueError):
        raise XmorphError(f"--init-from {path}: no expert.json beside it") from None
    for key in ("body", "algorithm", "seed", "algorithm_kwargs"):
        if info.get(key) != settings[key]:
            raise XmorphError(f"--init-from {path} was trained with {key} {info.get(key)!r}, not "
                              f"{settings[key]!r}; continue it with the same settings")
    if info.get("normalize_observations", False) != settings["normalize_observations"]:
        raise XmorphError(f"--init-from {path}: normalize_observations differs")
    if info["steps"] >= settings["steps"]:
        raise XmorphError(f"--init-from {path} has {info['steps']} steps already; ask for more with --steps")
    if settings["normalize_observations"]:
        _load_obs_normalization(env, path.parent / OBS_NORMALIZATION)
    model = cls.load(path, env=env, device="cpu")
    model.set_random_seed(settings["seed"])
    if hasattr(model, "learning_starts"):  # the replay buffer was not saved with the expert: fill it anew
        model.learning_starts += model.num_timesteps
    print(f"continuing {path} from {model.num_timesteps} to {settings['steps']} steps")
    return model, float(info.get("train_seconds", 0.0))


def _checkpoint(folder: Path, settings: dict[str, Any], every: int, seconds):
    """An SB3 callback that keeps one checkpoint (model, replay buffer, state.json) in `folder`, replaced
    atomically every `every` steps, so a crash mid-write leaves the previous one whole."""
    from stable_baselines3.common.callbacks import BaseCallback

    def replace(write, name: str) -> None:
        partial = folder / f".{name}.partial"  # has a suffix, so SB3 adds no .zip / .pkl of its own
        write(partial)
        partial.replace(folder / name)

    class Checkpoint(BaseCallback):
        saved_at = None

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            # after a rollout the replay buffer holds every step taken (at _on_step it lacks the current one)
            if self.saved_at is None:
                self.saved_at = self.num_timesteps - self.num_timesteps % every if every else 0
            if every and self.num_timesteps - self.saved_at >= every:
                self._save()

        def _on_training_end(self) -> None:
            if every and self.num_timesteps != self.saved_at:  # so that a later, longer run can go on from here
                self._save()

        def _save(self) -> None:
            self.saved_at = self.num_timesteps
            folder.mkdir(parents=True, exist_ok=True)
            replace(self.model.save, "model.zip")
            if getattr(self.model, "replay_buffer", None) is not None:
                replace(self.model.save_replay_buffer, "replay_buffer.pkl")
            state = {**settings, "num_timesteps": self.num_timesteps, "train_seconds": seconds()}
            if settings["normalize_observations"]:
                replace(lambda p: _save_obs_normalization(self.model.get_env(), p), OBS_NORMALIZATION)
            replace(lambda p: p.write_text(json.dumps(state, indent=2) + "\n"), "state.json")

    return Checkpoint()


def _save_obs_normalization(venv, path: Path) -> None:
    rms = venv.obs_rms
    with open(path, "wb") as f:  # a file object: np.savez would add .npz to a path without it
        np.savez(f, mean=rms.mean, var=rms.var, count=rms.count, clip=venv.clip_obs, epsilon=venv.epsilon)


def _load_obs_normalization(venv, path: Path) -> None:
    with np.load(path) as saved:
        venv.obs_rms.mean, venv.obs_rms.var = saved["mean"], saved["var"]
        venv.obs_rms.count = float(saved["count"])


def _obs_normalizer(path: Path):
    """VecNormalize's observation transform with the saved statistics, frozen."""
    if not path.is_file():
        raise XmorphError(f"{path.parent}/expert.json says the expert acts on normalised observations, "
                          f"but {path.name} is missing beside it")
    with np.load(path) as saved:
        mean, std = saved["mean"], np.sqrt(saved["var"] + float(saved["epsilon"]))
        clip = float(saved["clip"])
    return lambda obs: np.clip((np.asarray(obs) - mean) / std, -clip, clip)


def _progress(steps: int, label: str, done: int = 0):
    """A tqdm bar over env steps (SB3's own bar needs `rich`, which xmorph does not depend on)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=steps, initial=done, desc=label, unit="step", mininterval=2.0)

        def _on_step(self) -> bool:
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return Progress()


def expert_info(path: str | Path) -> dict[str, Any]:
    """The expert.json beside an expert's .zip, or {} for a plain Stable-Baselines3 model file."""
    try:
        return json.loads((Path(path).parent / "expert.json").read_text())
    except (OSError, ValueError):
        return {}


def _zip_algorithm(path: Path):
    """The SB3 algorithm that saved a model .zip, from the policy class the zip records (SAC, TD3, DDPG or
    PPO/A2C, whose policies are the same)."""
    import zipfile

    import stable_baselines3 as sb3

    try:
        with zipfile.ZipFile(path) as archive:
            module = json.loads(archive.read("data"))["policy_class"]["__module__"]
    except (OSError, KeyError, ValueError, TypeError, zipfile.BadZipFile):
        raise XmorphError(f"{path}: not a Stable-Baselines3 model file") from None
    for name, cls in (("sac", sb3.SAC), ("td3", sb3.TD3), ("ddpg", sb3.DDPG)):
        if f".{name}." in module:
            return cls
    return sb3.PPO


def load_expert_policy(path: str | Path):
    """``policy(obs) -> action``: the deterministic action of a saved SB3 model (.zip): an xmorph expert (with
    its expert.json) or any SAC, TD3, DDPG, PPO or A2C model file."""
    path = Path(path)
    if not path.is_file():
        raise XmorphError(f"no expert at {path}")
    info = expert_info(path)
    cls = _algorithm(info["algorithm"]) if "algorithm" in info else _zip_algorithm(path)
    model = cls.load(path, device="cpu")
    if info.get("normalize_observations"):
        normalize = _obs_normalizer(path.parent / OBS_NORMALIZATION)
        return lambda obs: model.predict(normalize(obs), deterministic=True)[0]
    return lambda obs: model.predict(np.asarray(obs), deterministic=True)[0]


def evaluate_expert(path: str | Path, body: str, episodes: int = 20, seed: int = 10_000) -> dict[str, float]:
    """Return of a saved expert on `body`'s standard task (the expert's own body, or a mismatched one)."""
    return _evaluate(load_expert_policy(path), body, episodes, seed)


def _evaluate(policy, body: str, episodes: int, seed: int = 10_000) -> dict[str, float]:
    task = GymTask(body)
    try:
        return task.evaluate(policy, episodes, seed=seed)
    finally:
        task.close()

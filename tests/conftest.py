import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

import xmorph  # noqa: E402,F401  (registers the built-in envs)


@pytest.fixture
def cli(capsys):
    """Run the CLI in-process; returns (exit code, stdout, stderr)."""
    from xmorph.cli import main

    def run(*argv: str):
        code = main(list(argv))
        out = capsys.readouterr()
        return code, out.out, out.err

    return run


@pytest.fixture
def random_flat_dataset(tmp_path):
    """``make(body, steps=None)``: a Minari dataset of one random-action episode of the body's standard task
    (at most `steps` steps); returns its folder."""
    import numpy as np

    from xmorph.demos import rollout, save_minari
    from xmorph.registration import make_task_env

    def make(body: str, steps: int | None = None):
        env = make_task_env(body, **({"max_episode_steps": steps} if steps else {}))
        rng = np.random.default_rng(0)
        folder = save_minari([rollout(env, lambda obs: rng.uniform(-1, 1, env.action_space.shape), seed=0)],
                             f"test/{body}-random-v0", env, tmp_path / f"data-{body}")
        env.close()
        return folder

    return make

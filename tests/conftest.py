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

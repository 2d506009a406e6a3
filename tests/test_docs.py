"""The documentation builds with `mkdocs build --strict`: no broken link, no missing page, no API entry that
names something gone, and the command-line reference is generated from the parser."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_docs_build_strictly_with_the_cli_reference_from_the_parser(tmp_path):
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                          "-d", str(tmp_path / "site")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    cli = (tmp_path / "site" / "reference" / "cli" / "index.html").read_text()
    for command in ("xmorph train", "xmorph evaluate", "xmorph suite", "xmorph controller train"):
        assert command in cli, command
    assert "--set" in cli and "<!-- xmorph-cli -->" not in cli
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text()
    assert 'id="xmorph.SAIL"' in api and 'id="xmorph.rl.algorithm.OnPolicyAlgorithm.learn"' in api

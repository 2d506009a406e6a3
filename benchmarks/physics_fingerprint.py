"""Does this install simulate as the committed results did? A fingerprint of the physics: the committed ant
expert run on the heavy ant over 20 seeded episodes (the mismatch suite's 'expert as is'), with the MuJoCo and
dm-control versions that produced it.

    python -m benchmarks.physics_fingerprint --name physics_fingerprint_pinned

An ant's rollout is chaotic: the same install gives another number on another CPU model or instruction set
(AVX-512 or not), so the result records the machine it ran on, and a number is only compared with one from the
same kind of machine. It is a benchmark, not a test, for that reason; the expected values for the committed
results are in docs/reproducing.md.
"""

from __future__ import annotations

import argparse
from importlib import metadata

from xmorph.assets import EXPERTS_DIR
from benchmarks.common import record_start, write_result
from xmorph.experts.trained import load_expert_policy
from xmorph.tasks import make_task


def fingerprint(imitator: str = "heavy_ant", expert: str = "ant", episodes: int = 20) -> dict:
    task = make_task(imitator, None)
    try:
        evaluation = task.evaluate(load_expert_policy(EXPERTS_DIR / expert / "expert.zip"), episodes)
    finally:
        task.close()
    return {"imitator": imitator, "expert": expert, "episodes": episodes, "mean_return": evaluation["mean_return"],
            "versions": {name: metadata.version(name) for name in ("mujoco", "dm-control", "gymnasium")}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--name", required=True)
    parser.add_argument("--note", default="")
    args = parser.parse_args()
    record_start()
    result = fingerprint()
    write_result(args.name, {"note": args.note, **result})
    print(result)


if __name__ == "__main__":
    main()

"""A controller's falls and speed along paths at a gain on its actions, against a limit (clip) on them: why the
ant's controller ships at gain 0.7.

    python -m benchmarks.probes.controller_gain [--controller PATH] [--walks 50]

For the open arena and the medium maze, `xmorph.controller.path_following` (600-step walks along random
paths, the subgoal 0.45 cells ahead) of the controller at gains 1, 0.85, 0.7 and of the gain-1 controller with
its actions clipped at 0.8, 0.7, 0.6. Writes benchmarks/results/controller_gain.json.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from benchmarks.common import record_start, write_result
from xmorph.assets import MORPHOLOGIES_DIR
from xmorph.controller import ControllerConfig, path_following
from xmorph.rl.policy import load_policy_module


class _Clipped:
    """The controller at gain 1 with its actions clipped at +-`limit`."""

    def __init__(self, controller, limit: float):
        self.controller, self.limit = controller, limit

    def frozen_act(self):
        act, limit = self.controller.frozen_act(), self.limit
        return lambda obs: np.clip(act(obs), -limit, limit)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--controller", default=str(MORPHOLOGIES_DIR / "ant" / "controller.pt"))
    parser.add_argument("--walks", type=int, default=50)
    args = parser.parse_args()
    torch.set_num_threads(1)
    record_start()
    rows = []
    for maze in ("arena", "medium"):
        cfg = ControllerConfig(maze=maze)
        for gain in (1.0, 0.85, 0.7):
            result = path_following(load_policy_module(args.controller).with_gain(gain), cfg, episodes=args.walks)
            rows.append({"maze": maze, "gain": gain, "clip": None, **result})
            print(rows[-1], flush=True)
        for limit in (0.8, 0.7, 0.6):
            result = path_following(_Clipped(load_policy_module(args.controller).with_gain(1.0), limit), cfg,
                                    episodes=args.walks)
            rows.append({"maze": maze, "gain": 1.0, "clip": limit, **result})
            print(rows[-1], flush=True)
    print(f"wrote {write_result('controller_gain', {'controller': args.controller, 'walks': args.walks, 'rows': rows})}")


if __name__ == "__main__":
    main()

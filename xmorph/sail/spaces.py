"""Which part of a body's state SAIL aligns: the whole state (same body) or the shared goal space (x, y in cells).

A body state is x, y in metres followed by the rest of the body's observation (`Trajectory.states`). The SAIL
state is ``body_state[..., index] * scale``: the state predictor, the inverse model's targets and the
Wasserstein critic all live there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class StateSpace:
    index: tuple[int, ...]
    scale: float = 1.0

    @classmethod
    def full(cls, state_dim: int) -> StateSpace:
        return cls(tuple(range(state_dim)), 1.0)

    @classmethod
    def goal(cls, cell_size: float) -> StateSpace:
        return cls((0, 1), 1.0 / cell_size)

    @property
    def dim(self) -> int:
        return len(self.index)

    def __call__(self, body_states: np.ndarray | torch.Tensor):
        return body_states[..., list(self.index)] * self.scale

"""Behavioural cloning: regress the expert's actions on what the policy observes (needs expert actions, so the
expert and the imitator must share an action space: the same body, or a mismatched copy of it).

The policy is SAIL's (`ActorCritic`'s Gaussian MLP, inputs normalised by the demonstrations' statistics), so
a BC policy can also initialise GAIL ("BC-initialised GAIL" of the paper's tables) or be compared with SAIL's
pre-trained policy directly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from xmorph.demos import Trajectory
from xmorph.errors import XmorphError
from xmorph.rl.nets import as_tensor
from xmorph.rl.ppo import ActorCritic


@dataclass
class BCConfig:
    updates: int = 5000
    batch_size: int = 256
    lr: float = 1e-3
    seed: int = 0
    hidden: tuple[int, ...] = (256, 256, 256)


def behavioural_cloning(demos: Sequence[Trajectory], ac: ActorCritic, cfg: BCConfig = BCConfig()) -> list[float]:
    """Fit `ac.policy`'s mean to the demonstrations' actions (MSE); returns the loss every 100 updates."""
    obs = np.concatenate([d.policy_inputs()[:-1] for d in demos])  # the last observation has no action
    actions = np.concatenate([d.actions for d in demos])
    if actions.shape[1] != ac.policy.kwargs["act_dim"]:
        raise XmorphError(f"behavioural cloning needs the expert's actions in the imitator's action space: the "
                          f"demonstrations act with {actions.shape[1]} dims, the imitator with "
                          f"{ac.policy.kwargs['act_dim']}")
    ac.policy.normalizer.fit(obs)
    obs_t, actions_t = as_tensor(obs), as_tensor(actions).clamp(-1.0, 1.0)
    gen = torch.Generator().manual_seed(cfg.seed)
    opt = torch.optim.Adam(ac.policy.mean.parameters(), lr=cfg.lr)
    history = []
    for k in range(cfg.updates):
        idx = torch.randint(len(obs_t), (cfg.batch_size,), generator=gen)
        loss = (ac.policy(obs_t[idx])[0] - actions_t[idx]).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if k % 100 == 0:
            history.append(float(loss.detach()))
    return history

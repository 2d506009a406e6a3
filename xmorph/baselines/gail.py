"""GAIL (Ho & Ermon, 2016): D(s, a) = sigmoid(logit(s, a)) on state-action pairs, reward -log(1 - D), which is
softplus(logit). Needs the expert's actions in the imitator's action space. With ``bc_init=True``, the paper's
BC-initialised GAIL."""

from __future__ import annotations

from typing import ClassVar

import torch
from torch import nn
from torch.nn import functional as F

from xmorph.baselines.adversarial import AdversarialImitation, Discriminator
from xmorph.errors import XmorphError
from xmorph.rl.nets import mlp


class GAILDiscriminator(Discriminator):
    def __init__(self, state_dim: int, act_dim: int, hidden: tuple[int, ...]):
        super().__init__(state_dim)
        self.net = mlp(state_dim + act_dim, 1, hidden, nn.Tanh)

    def logits(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        return self.net(torch.cat([self.state_norm(s), a.clamp(-1.0, 1.0)], dim=-1)).squeeze(-1)

    @torch.no_grad()
    def reward(self, s, a, s_next, done, log_pi) -> torch.Tensor:
        return F.softplus(self.logits(s, a, s_next, done, log_pi))  # -log(1 - D)


class GAIL(AdversarialImitation):
    """Generative adversarial imitation learning on xmorph's PPO: ``GAIL(expert=..., imitator=..., ...)``."""

    name: ClassVar[str] = "gail"
    label: ClassVar[str] = "GAIL"

    def _discriminator(self) -> GAILDiscriminator:
        if self.expert["a"].shape[1] != self.task.act_dim:
            raise XmorphError("GAIL discriminates state-action pairs: the expert must act in the imitator's "
                              "action space (use AIRL or SAIL across bodies)")
        return GAILDiscriminator(self.task.state_dim, self.task.act_dim, self.config.disc_hidden)


class BCGAIL(GAIL):
    """GAIL whose policy starts from behavioural cloning (the paper's BC-initialised GAIL)."""

    name: ClassVar[str] = "bc_gail"
    label: ClassVar[str] = "BC-GAIL"

    @classmethod
    def _make_config(cls, config, overrides):
        return super()._make_config(config, {**overrides, "bc_init": True})

"""SAIL (Liu et al., ICLR 2020): state alignment based imitation learning, Algorithm 1 of the paper.

Local alignment: a state predictor `f` (beta-VAE) proposes the next state, the imitator's inverse dynamics `g`
turns it into an action, and the action prior N(g(s, f(s)), sigma^2) regularises the policy. Global alignment: a
Wasserstein critic on states gives the reward. PPO with a KL term to the prior optimises the policy.
"""

from xmorph.sail.algorithm import SAIL, SAILConfig
from xmorph.sail.critic import WassersteinCritic
from xmorph.sail.inverse import InverseDynamics
from xmorph.sail.prior import ActionPrior
from xmorph.sail.vae import StatePredictor

__all__ = ["SAIL", "ActionPrior", "InverseDynamics", "SAILConfig", "StatePredictor", "WassersteinCritic"]

"""Generic on-policy RL that every xmorph method shares: networks, policies and their checkpoints, PPO with an
optional KL prior, collection, and the `OnPolicyAlgorithm` loop."""

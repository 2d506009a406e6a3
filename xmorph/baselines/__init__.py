"""What a user would try instead of SAIL, run on the same environments, PPO and evaluation as SAIL."""

# A body with other dynamics than the expert's (heavy, light, disabled ant or swimmer) in the same state space.
# Chosen by SAIL when the expert and the imitator differ on a standard task (no maze). Why: docs/why-defaults.md.
description: another body's dynamics in the expert's own state space (the paper's appendix, Tables 4-5)
fields:
  kl_coef: 0.1                # the prior is fit to where the expert went and may carry a failure of its own
  sigma: 0.3                  # the std the baselines' policies start from
  explore: bc                 # explore with a behavioural-cloning policy (the authors' transfer mode)
  explore_steps: 50000        # g of an 8-joint ant needs the data
  pretrain_rounds: 2          # DAgger: fit the policy to the prior where the policy itself goes

# One body imitating itself: the paper's settings, as SAILConfig's defaults give them, with one change.
# Why: docs/why-defaults.md.
description: one body imitating itself (the paper's standard benchmark)
fields:
  inverse_pretrain_updates: 20000   # g fit on the demonstrations and the exploration to convergence, not 4000 steps

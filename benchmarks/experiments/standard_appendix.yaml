# The paper's appendix in full (Tables 6-11): six tasks x 5, 10, 20, 50 demonstrations x five methods x 3 seeds,
# 1M env steps per cell (360 cells): a cluster's work, e.g.
#   xmorph suite benchmarks/experiments/standard_appendix.yaml --address HEAD:6379 --out /shared/standard
# Humanoid needs an expert first: xmorph expert train --morphology humanoid --algo sac --steps 3000000 (a body
# YAML for Humanoid-v5 as for the others under xmorph/assets/morphologies/).
description: >-
  The standard imitation benchmark of the paper's appendix: each body imitates its own expert from 5, 10, 20 and
  50 demonstrations; BC, GAIL, BC-initialised GAIL, AIRL and SAIL (init and final).
demos: expert
methods: [bc, gail, bc_gail, airl, sail]
score_init: true
seeds: [0, 1, 2]
steps: 1000000
eval_episodes: 20
groups:
  - {imitators: [swimmer, hopper, walker2d, ant, half_cheetah, humanoid], num_demos: 5}
  - {imitators: [swimmer, hopper, walker2d, ant, half_cheetah, humanoid], num_demos: 10}
  - {imitators: [swimmer, hopper, walker2d, ant, half_cheetah, humanoid], num_demos: 20}
  - {imitators: [swimmer, hopper, walker2d, ant, half_cheetah, humanoid], num_demos: 50}

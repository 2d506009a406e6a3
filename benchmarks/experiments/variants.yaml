# A new body in half an hour: variants of the ant with no controller of their own adapt the ant's, then SAIL's
# default main job (100 iterations) in the U-maze.
#   xmorph --morphology-dir benchmarks/bodies suite benchmarks/experiments/variants.yaml --out runs/variants
description: >-
  Variants of the ant (heavy, light, long-legged) crossing the U-maze from point demonstrations, each adapting
  the ant's controller to its own physics first; success over 100 episodes.
expert: point
imitators: [heavy_ant, light_ant, long_legged_ant]
mazes: [umaze]
methods: [sail]
seeds: [0]
eval_episodes: 100
score_init: true

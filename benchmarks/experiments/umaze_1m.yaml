# Point -> ant in the U-maze at 1M env steps (488 iterations), the antmaze table's SAIL and init rows.
#   xmorph suite benchmarks/experiments/umaze_1m.yaml --out runs/umaze_1m
description: >-
  Cross-morphology SAIL, point -> ant, U-maze: SAIL's init and its final policy after 488 iterations (999,424
  env steps), success over 100 episodes per seed.
expert: point
imitators: [ant]
mazes: [umaze]
methods: [sail]
seeds: [0, 1, 2]
iterations: 488
eval_episodes: 100
score_init: true

# Point -> ant in the large maze at 1M env steps (488 iterations), with the subgoals the maze's YAML sets.
#   xmorph suite benchmarks/experiments/large_1m.yaml --out runs/large_1m
description: >-
  Cross-morphology SAIL, point -> ant, large maze: SAIL's init and its final policy after 488 iterations
  (999,424 env steps), success over 100 episodes per seed.
expert: point
imitators: [ant]
mazes: [large]
methods: [sail]
seeds: [0, 1, 2]
iterations: 488
eval_episodes: 100
score_init: true

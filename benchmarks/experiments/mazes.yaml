# Point -> ant in every built-in maze, at gymnasium-robotics' time limits (U 700, medium and large 1000 steps),
# each cell the default command `xmorph train --expert point --imitator ant --maze NAME --seed S`.
#   xmorph suite benchmarks/experiments/mazes.yaml --out runs/mazes
description: >-
  Cross-morphology SAIL, point -> ant, in the U, medium and large mazes: SAIL's init and its final policy after
  the default command's 100 iterations (204,800 env steps), success over 100 episodes per seed.
expert: point
imitators: [ant]
mazes: [umaze, medium, large]
methods: [sail]
seeds: [0, 1, 2]
iterations: 100
eval_episodes: 100
score_init: true

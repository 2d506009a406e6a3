# A robot of another kind: the point's demonstrations teach the wheeled rover (its own MJCF, its controller
# trained from scratch by `xmorph controller train --morphology rover` and shipped beside it).
#   xmorph suite benchmarks/experiments/rover.yaml --out runs/rover
description: >-
  Point -> rover in the U, medium and large mazes: SAIL's default main job (100 iterations) steering the
  rover's controller at the state predictor's subgoals; SAIL's init and final policy, success over 100 episodes.
expert: point
imitators: [rover]
mazes: [umaze, medium, large]
methods: [sail]
seeds: [0]
iterations: 100
eval_episodes: 100
score_init: true

description: >-
  Cross-morphology imitation: the point mass's planned U-maze demonstrations teach the ant, SAIL's init (the
  controller steered at the state predictor's subgoals) and final policy scored over the same episodes.
expert: point
imitators: [ant]
mazes: [umaze]
methods: [sail]
seeds: [0, 1, 2]
iterations: 100
eval_episodes: 100
score_init: true

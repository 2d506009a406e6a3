# What a user would try instead of SAIL for point -> ant in the U-maze, and SAIL point -> point, the antmaze
# table's other rows. Baseline (a), the shipped controller steered straight at the goal, is one evaluation:
#   xmorph evaluate xmorph/assets/morphologies/ant/controller.pt --morphology ant --maze umaze --episodes 100
#   xmorph suite benchmarks/experiments/umaze_baselines.yaml --out runs/umaze_baselines
description: >-
  U-maze baselines: plain PPO on AntMaze's dense reward exp(-distance) with SAIL's policy network and no
  demonstrations (1M ant steps); SAIL point -> point with the default prior and with the CI learning test's weak
  one; success over 100 episodes per seed.
mazes: [umaze]
eval_episodes: 100
set: {eval_every: 10, eval_episodes: 20, checkpoint_every: 10}
groups:
  - label: dense
    methods: [ppo]
    imitators: [ant]
    seeds: [0, 1, 2]
    steps: 1000000
    set: {eval_every: 25, eval_episodes: 20, checkpoint_every: 25}
  - label: default
    methods: [sail]
    expert: point
    imitators: [point]
    iterations: 200
    score_init: true
  - label: weak
    methods: [sail]
    expert: point
    imitators: [point]
    iterations: 100
    score_init: true
    set: {eval_every: 10, eval_episodes: 20, checkpoint_every: 10, num_demos: 5, inverse_from_demos: false,
          explore_steps: 2000, lookahead: 1}

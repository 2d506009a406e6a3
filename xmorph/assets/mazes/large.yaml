name: large
title: Large
description: gymnasium-robotics LARGE_MAZE; start top-left, goal bottom-right (as D4RL antmaze-large).
map:
  - [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
  - [1, r, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1]
  - [1, 0, 1, 1, 0, 1, 0, 1, 0, 1, 0, 1]
  - [1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1]
  - [1, 0, 1, 1, 1, 1, 0, 1, 1, 1, 0, 1]
  - [1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 1]
  - [1, 1, 0, 1, 0, 1, 0, 1, 0, 1, 1, 1]
  - [1, 0, 0, 1, 0, 0, 0, 1, 0, 0, g, 1]
  - [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
max_episode_steps: {point: 800, ant: 1000, default: 1000}   # PointMaze_Large-v3, AntMaze_Large-v5
# The ant runs out of its 1000 steps here with subgoals 0.4 cells ahead and its own controller: subgoals 0.8
# ahead and a controller trained further in these corridors, for speed, make it walk faster (docs/experiments/
# antmaze.md, "Every maze"). That controller falls more, and SAIL's iterations drift from its init: a stronger
# pull to the prior (kl_coef 3, as for a variant) keeps them closer. Other bodies, the ant's variants too, keep
# the preset's: the heavy ant falls when it hurries ("New bodies").
presets:
  cross_body:
    ant: {subgoal_cells: 0.8, min_subgoal_cells: 0.8, kl_coef: 3.0, controller: large/ant/controller.pt}

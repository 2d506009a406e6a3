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

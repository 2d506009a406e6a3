name: medium
title: Medium
description: gymnasium-robotics MEDIUM_MAZE; start top-left, goal bottom-right (as D4RL antmaze-medium).
map:
  - [1, 1, 1, 1, 1, 1, 1, 1]
  - [1, r, 0, 1, 1, 0, 0, 1]
  - [1, 0, 0, 1, 0, 0, 0, 1]
  - [1, 1, 0, 0, 0, 1, 1, 1]
  - [1, 0, 0, 1, 0, 0, 0, 1]
  - [1, 0, 1, 0, 0, 1, 0, 1]
  - [1, 0, 0, 0, 1, 0, g, 1]
  - [1, 1, 1, 1, 1, 1, 1, 1]
max_episode_steps: {point: 600, ant: 1000, default: 1000}   # PointMaze_Medium-v3, AntMaze_Medium-v5

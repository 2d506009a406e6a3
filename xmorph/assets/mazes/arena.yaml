# An open arena for maze-independent skills, such as training a body's goal-conditioned controller.
name: arena
title: Arena
description: Open 7x7-cell floor inside a wall; starts in the centre, goals anywhere else.
map:
  - [1, 1, 1, 1, 1, 1, 1, 1, 1]
  - [1, 0, 0, 0, 0, 0, 0, 0, 1]
  - [1, 0, 0, 0, 0, 0, 0, 0, 1]
  - [1, 0, 0, 0, 0, 0, 0, 0, 1]
  - [1, 0, 0, 0, r, 0, 0, 0, 1]
  - [1, 0, 0, 0, 0, 0, 0, 0, 1]
  - [1, 0, 0, 0, 0, 0, 0, 0, 1]
  - [1, 0, 0, 0, 0, 0, 0, 0, 1]
  - [1, 1, 1, 1, 1, 1, 1, 1, 1]
max_episode_steps: {point: 300, ant: 500, default: 500}

# The U-maze of the paper (Section 5.1.2) and D4RL: start at one end of the U, goal at the other.
name: umaze
title: UMaze
description: U-shaped corridor; start at one tip, goal at the other (gymnasium-robotics U_MAZE).
map:               # 1 wall, 0 free, r start, g goal (rows from the top; gymnasium-robotics layout)
  - [1, 1, 1, 1, 1]
  - [1, r, 0, 0, 1]
  - [1, 1, 1, 0, 1]
  - [1, g, 0, 0, 1]
  - [1, 1, 1, 1, 1]
max_episode_steps: {point: 300, ant: 700, default: 700}   # PointMaze_UMaze-v3, AntMaze_UMaze-v5
# The ant catches its legs on the U's inner corner when its subgoals lie 0.4 cells ahead: it heads for a point
# past the turn and cuts it. Subgoals 0.25 ahead, still aimed through at the preset's 0.4 so that it walks as fast,
# keep it off the corner (docs/experiments/antmaze.md, "How the failures happen"). Other bodies keep the preset's.
presets:
  cross_body:
    ant: {subgoal_cells: 0.25}

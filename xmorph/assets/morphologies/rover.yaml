# A body of another kind than the ant, the "add your robot" example: a wheeled differential-drive rover with its
# own MJCF (rover/rover.xml), driven by two wheel-speed targets. Its controller is trained from scratch by
# `xmorph controller train --morphology rover` (it is no variant of a body that has one).
name: rover
description: Differential-drive rover (two driven wheels, a caster; wheel-speed control, 20 Hz).
mjcf: rover/rover.xml
frame_skip: 5            # 0.01 s x 5: 20 Hz control, as the ant
env_kwargs:
  unobserved_joints: [left_wheel, right_wheel]   # wheel angles grow with the distance driven: not state
goal:
  index: [0, 1]          # observation = qpos (x, y, z, quaternion) + qvel
  in_observation: false  # x, y are dropped, as AntMaze does: the controller works the same anywhere
maze:
  cell_size: 1.0         # metres per maze cell, as the point's: a rover crosses one in about a second
  wall_height: 0.3
upright:
  body: torso
  min: 0.5               # a rover whose chassis tips past 60 degrees has flipped

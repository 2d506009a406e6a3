# The point mass of gymnasium-robotics' PointMaze: a ball pushed by a force in x and y.
name: point
description: Point mass of PointMaze (2-D force control, 100 Hz), the demonstrator of the cross-morphology maze task.
mjcf: gymnasium_robotics:envs/assets/point/point.xml
env: gymnasium_robotics.envs.maze.point:PointEnv
frame_skip: 1
goal:
  index: [0, 1]          # observation = [x, y, vx, vy]
  in_observation: true   # PointMaze keeps x, y in the observation
maze:
  cell_size: 1.0         # PointMaze: 1 m cells
  wall_height: 0.4

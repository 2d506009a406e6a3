# Gymnasium's Ant-v5 quadruped, simulated by Gymnasium's own AntEnv exactly as AntMaze_*-v5 does.
name: ant
description: Gymnasium Ant-v5 quadruped (8 actuators, 20 Hz), the imitator of the cross-morphology maze task.
mjcf: gymnasium:envs/mujoco/assets/ant.xml
env: gymnasium.envs.mujoco.ant_v5:AntEnv
env_kwargs:
  exclude_current_positions_from_observation: false   # x, y are read from the observation, then dropped
  include_cfrc_ext_in_observation: false              # 27-d observation instead of AntMaze's 105-d
  reset_noise_scale: 0.0                              # as AntMaze_*-v5
frame_skip: 5
task: Ant-v5           # the standard Gymnasium task of this body (dynamics-mismatch suite)
task_state_dims: 27    # Ant-v5 observes qpos[2:] and qvel (27), then 78 contact forces: not state
root_joint: root
goal:
  index: [0, 1]
  in_observation: false  # AntMaze drops x, y from the observation
maze:
  cell_size: 4.0         # AntMaze: 4 m cells
  wall_height: 0.5
upright:
  body: torso            # an ant whose torso z axis points below the horizon has flipped: failure
  min: 0.0

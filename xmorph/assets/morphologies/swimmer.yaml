# Gymnasium's Swimmer-v5: three capsules in a viscous fluid, two hinge motors (the paper's mismatch rows).
name: swimmer
description: Gymnasium Swimmer-v5 (2 actuators, 25 Hz), base of the heavy, light and disabled swimmers.
mjcf: gymnasium:envs/mujoco/assets/swimmer.xml
env: gymnasium.envs.mujoco.swimmer_v5:SwimmerEnv
env_kwargs:
  exclude_current_positions_from_observation: false   # x, y first, so the goal space can read them
frame_skip: 4
task: Swimmer-v5
root_joint: slider1
goal:
  index: [0, 1]
  in_observation: true

# Gymnasium's Walker2d-v5: a planar biped (the paper's standard imitation benchmark, appendix).
name: walker2d
description: Gymnasium Walker2d-v5 (6 actuators, 125 Hz), a body of the standard imitation benchmark.
mjcf: gymnasium:envs/mujoco/assets/walker2d_v5.xml
env: gymnasium.envs.mujoco.walker2d_v5:Walker2dEnv
frame_skip: 4
task: Walker2d-v5
root_joint: rootx

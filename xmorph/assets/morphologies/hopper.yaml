# Gymnasium's Hopper-v5: a one-legged planar hopper (the paper's standard imitation benchmark, Table 1).
name: hopper
description: Gymnasium Hopper-v5 (3 actuators, 125 Hz), a body of the standard imitation benchmark.
mjcf: gymnasium:envs/mujoco/assets/hopper.xml
env: gymnasium.envs.mujoco.hopper_v5:HopperEnv
frame_skip: 4
task: Hopper-v5
root_joint: rootx

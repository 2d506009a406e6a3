# Gymnasium's HalfCheetah-v5: a planar two-legged runner (the paper's standard imitation benchmark, Table 1).
name: half_cheetah
description: Gymnasium HalfCheetah-v5 (6 actuators, 20 Hz), a body of the standard imitation benchmark.
mjcf: gymnasium:envs/mujoco/assets/half_cheetah.xml
env: gymnasium.envs.mujoco.half_cheetah_v5:HalfCheetahEnv
frame_skip: 5
task: HalfCheetah-v5
root_joint: rootx

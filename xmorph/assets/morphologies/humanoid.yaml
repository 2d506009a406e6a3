# Gymnasium's Humanoid-v5: the appendix's largest body. Its SAC expert needs millions of steps, a cluster's or a
# GPU machine's work (docs/experiments/standard.md); nothing here trains it.
name: humanoid
description: Gymnasium Humanoid-v5 (17 actuators, 67 Hz), a body of the standard imitation benchmark.
mjcf: gymnasium:envs/mujoco/assets/humanoid.xml
env: gymnasium.envs.mujoco.humanoid_v5:HumanoidEnv
frame_skip: 5
task: Humanoid-v5
task_state_dims: 45    # Humanoid-v5 observes qpos[2:] and qvel (45), then inertias and forces: not state
root_joint: root

# Another body, with a goal-conditioned controller, follows the expert's goal-space path (point -> ant in a maze).
# Chosen by SAIL when the expert and the imitator differ and a maze is named. Why each value: docs/why-defaults.md.
description: another body follows the expert's goal-space path through its goal-conditioned controller
fields:
  controller: auto            # the imitator's shipped controller, else one trained first
  subgoal_cells: 0.4          # subgoals 0.4 cells ahead of the expert, whatever its control rate
  min_subgoal_cells: 0.4      # closer subgoals are aimed through
  final_approach_cells: 0.5   # within half a cell of the goal, the goal itself is the subgoal
  demo_noise: 0.6             # noisier point demonstrations: f also sees the way back to a corridor's centre
  predictor: mlp              # a plain MLP as f (the paper's Table 3 "None"): steadier subgoals across seeds
  critic_hidden: [64, 64]     # phi on the 2-d goal space: a small critic, a tenth of the 3x256's time
  num_envs: 2                 # an iteration's steps in two envs at once (blocks of 1024 >= the mazes' limits)
  value_hidden: [64, 64]      # the value network: 2x64, not 3x256, which held most of the weights PPO trains
  eval_every: 20              # five progress evaluations in the default 100 iterations, not ten
  ppo:
    minibatch_size: 256       # PPO's minibatches of 256, not 128: half the steps, each cheaper per state

description: >-
  The paper's standard imitation benchmark (Section 5.2, Table 1): Hopper and HalfCheetah imitate their own
  expert from 10 and 50 demonstrations, BC, GAIL, BC-initialised GAIL, AIRL and SAIL (its init scored too) on
  the same demonstrations and the same PPO, 1M env steps per cell.
demos: expert
methods: [bc, gail, bc_gail, airl, sail]
score_init: true
seeds: [0, 1]
steps: 1000000
eval_episodes: 20
groups:
  - {imitators: [hopper, half_cheetah], num_demos: 10}
  - {imitators: [hopper, half_cheetah], num_demos: 50}

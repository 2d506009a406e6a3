# The committed dynamics-mismatch table (docs/results/mismatch.md): each group is the settings its rows were
# measured at (SAIL at the mismatch_body preset's kl_coef 0.1; PPO's steps KL-limited on the ants; the heavy ant
# at the paper's sigma 0.1).
#   xmorph suite benchmarks/experiments/mismatch.yaml --out runs/mismatch
description: >-
  Heavy, light and disabled ants and swimmers imitating the expert of their standard body (the paper's
  appendix, Tables 4-5), SAIL against BC, GAIL and AIRL on the same 20 demonstrations, 300k env steps per cell.
demos: expert
num_demos: 20
steps: 300000
eval_episodes: 20
groups:
  - imitators: [heavy_swimmer, light_swimmer, disabled_swimmer]
    methods: [sail, bc, gail, airl]
    seeds: [0, 1]
  - imitators: [light_ant, disabled_ant]
    methods: [sail, bc, gail, airl]
    seeds: [0, 1, 2]
    set: {ppo.target_kl: 0.02}
  - imitators: [heavy_ant]
    methods: [bc, gail, airl]
    seeds: [0, 1, 2]
    set: {ppo.target_kl: 0.02}
  - imitators: [heavy_ant]
    methods: [sail]
    seeds: [0, 1, 2]
    set: {ppo.target_kl: 0.02, sigma: 0.1}

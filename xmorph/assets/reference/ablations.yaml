# The paper's ablations on the standard benchmark (appendix). The tasks are the paper's v2 ones; xmorph runs v5.
# vae_bc (Table 4): BC whose policy is a beta-VAE from the observation to the action, at each beta, against plain
# BC ("null"): return, mean and std, 50 demonstrations.
vae_bc:
  half_cheetah:
    0.1: [230.52, 13.26]
    0.01: [1320.04, 15.43]
    0.001: [3306.91, 12.51]
    null: [4813.20, 1949.26]
  hopper:
    0.1: [203.87, 14.39]
    0.01: [438.10, 20.43]
    0.001: [3303.72, 10.46]
    null: [3525.87, 6.74]
# state_predictor_beta (Table 3): SAIL's return at each beta of the state predictor's beta-VAE, "null" the plain
# MLP; HalfCheetah at 50 and 20 demonstrations (the policy pre-trained on given demonstrations: "init"), and the
# HeavyAnt's init and final.
state_predictor_beta:
  half_cheetah_50: {0.2: 2007.86, 0.15: 2653.04, 0.1: 7102.29, 0.05: 5933.28, 0.01: 5893.17, 0.005: 4415.04, null: 4759.69}
  half_cheetah_20: {0.2: 1289.21, 0.15: 1151.93, 0.1: 1797.44, 0.05: 2215.71, 0.01: 1982.62, 0.005: 1369.57, null: 1123.79}
  heavy_ant_init: {0.2: 258.91, 0.15: 1149.65, 0.1: 1219.34, 0.05: 987.72, 0.01: 740.54, 0.005: 320.54, null: 359.15}
  heavy_ant_final: {0.2: 282.13, 0.15: 1502.68, 0.1: 5208.45, 0.05: 4850.62, 0.01: 1921.26, 0.005: 399.31, null: -62.13}

# The paper's ablations on the standard benchmark (Appendix: Tables 3 and 4, Figure 4a), each imitating the
# body's own committed expert:
#   xmorph suite benchmarks/experiments/standard_ablations.yaml --out runs/standard_ablations
# Table 4 is offline (BC only, minutes); Table 3 and Figure 4a train SAIL for 1M env steps per cell.
description: >-
  Ablations: VAE-BC at beta 0.1 / 0.01 / 0.001 against plain BC on HalfCheetah-50 and Hopper-50 (Table 4); the
  state predictor's beta and the plain MLP on HalfCheetah-50 (init), HalfCheetah-20 (init and final) and the heavy
  ant (init and final) (Table 3); SAIL without the
  Wasserstein reward and without the KL term on HalfCheetah-20 (Figure 4a); the group `sail`, the whole method, is
  both Table 3's beta 0.05 (the default) and Figure 4a's reference.
demos: expert
seeds: [0]
eval_episodes: 20
groups:
  - label: table4
    methods: [bc]
    imitators: [half_cheetah, hopper]
    num_demos: 50
    grid: {vae_beta: [0.1, 0.01, 0.001, null]}
  - label: table3
    methods: [sail]
    imitators: [half_cheetah]
    num_demos: 20
    steps: 1000000
    score_init: true
    grid: {beta: [0.2, 0.15, 0.1, 0.01, 0.005]}
  - label: table3_mlp
    methods: [sail]
    imitators: [half_cheetah]
    num_demos: 20
    steps: 1000000
    score_init: true
    set: {predictor: mlp}
  # Table 3's HalfCheetah-50 column: the init at each beta (beta 0.05 included) and with the MLP.
  - label: table3_50
    methods: [sail]
    imitators: [half_cheetah]
    num_demos: 50
    steps: 1000000
    score_init: true
    grid: {beta: [0.2, 0.15, 0.1, 0.05, 0.01, 0.005]}
  - label: table3_50_mlp
    methods: [sail]
    imitators: [half_cheetah]
    num_demos: 50
    steps: 1000000
    score_init: true
    set: {predictor: mlp}
  # Table 3's HeavyAnt columns: the mismatch suite's heavy ant (its settings: docs/experiments/mismatch.md),
  # taught by the shipped ant expert, so run without --experts-dir; init and final at each beta.
  - label: table3_heavy_ant
    methods: [sail]
    imitators: [heavy_ant]
    num_demos: 20
    steps: 300000
    score_init: true
    set: {ppo.target_kl: 0.02, sigma: 0.1}
    grid: {beta: [0.2, 0.15, 0.1, 0.05, 0.01, 0.005]}
  - label: table3_heavy_ant_mlp
    methods: [sail]
    imitators: [heavy_ant]
    num_demos: 20
    steps: 300000
    score_init: true
    set: {ppo.target_kl: 0.02, sigma: 0.1, predictor: mlp}
  # The whole method: Table 3's beta 0.05 (the default) and Figure 4a's reference curve.
  - label: sail
    methods: [sail]
    imitators: [half_cheetah]
    num_demos: 20
    steps: 1000000
    score_init: true
  - label: no_wasserstein
    methods: [sail]
    imitators: [half_cheetah]
    num_demos: 20
    steps: 1000000
    set: {use_wasserstein: false}
  - label: no_kl
    methods: [sail]
    imitators: [half_cheetah]
    num_demos: 20
    steps: 1000000
    set: {use_kl: false}

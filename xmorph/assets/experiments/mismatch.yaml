description: >-
  The paper's dynamics-mismatch suite (appendix, Tables 4-5): heavy, light and disabled ants and swimmers imitate
  the expert of their standard body with SAIL, BC, GAIL, BC-initialised GAIL and AIRL, on the same demonstrations
  and the same PPO.
demos: expert
num_demos: 20
imitators: [heavy_ant, light_ant, disabled_ant, heavy_swimmer, light_swimmer, disabled_swimmer]
methods: [sail, bc, gail, bc_gail, airl]
seeds: [0]
steps: 300000
eval_episodes: 20

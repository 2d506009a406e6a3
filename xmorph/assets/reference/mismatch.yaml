# The paper's dynamics-mismatch bodies (appendix, Tables 4-5): the standard body whose expert teaches each,
# and the paper's SAIL return and expert return, printed beside ours in the mismatch tables.
bodies:
  disabled_ant:
    expert: ant
    sail: 3305.71
    expert_return: 6190.9
  heavy_ant:
    expert: ant
    sail: 5608.47
    expert_return: 6190.9
  light_ant:
    expert: ant
    sail: 4335.46
    expert_return: 6190.9
  disabled_swimmer:
    expert: swimmer
    sail: 287.71
    expert_return: 332.88
  heavy_swimmer:
    expert: swimmer
    sail: 286.4
    expert_return: 332.88
  light_swimmer:
    expert: swimmer
    sail: 342.61
    expert_return: 332.88

# A user's variant of the ant: all four legs 1.2x as long (thigh, shin and foot alike), the same joints and
# actuators, so it adapts the ant's shipped controller to its own physics when it first trains.
name: long_legged_ant
base: ant
description: Ant whose four legs are 1.2x as long.
modify:
  length: {front_left_leg: 1.2, front_right_leg: 1.2, back_leg: 1.2, right_back_leg: 1.2}

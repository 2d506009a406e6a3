# A user-written morphology: the standard ant with every leg 1.3x longer. No Python needed.
name: long_leg_ant
base: ant
description: Ant with all four legs 1.3x longer.
modify:
  length: {front_left_leg: 1.3, front_right_leg: 1.3, back_leg: 1.3, right_back_leg: 1.3}

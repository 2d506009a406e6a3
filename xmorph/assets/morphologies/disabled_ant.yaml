# The paper's DisabledAnt: the two front legs shortened to three quarters (thigh, shin and foot alike).
name: disabled_ant
base: ant
description: Ant whose two front legs are 0.75x as long (dynamics-mismatch imitator).
modify:
  length: {front_left_leg: 0.75, front_right_leg: 0.75}

# The paper's LightAnt: a tenth of the standard ant's density.
name: light_ant
base: ant
description: Ant with density x0.1 (dynamics-mismatch imitator).
modify:
  density: 0.1

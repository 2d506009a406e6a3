# The paper's HeavyAnt (appendix, Table 5): twice the density and twice the actuator gear of the standard ant.
name: heavy_ant
base: ant
description: Ant with density x2 and gear x2 (dynamics-mismatch imitator).
modify:
  density: 2.0
  gear: 2.0

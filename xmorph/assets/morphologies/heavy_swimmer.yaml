# The paper's HeavySwimmer: 2.5 times the standard swimmer's density.
name: heavy_swimmer
base: swimmer
description: Swimmer with density x2.5 (dynamics-mismatch imitator).
modify:
  density: 2.5

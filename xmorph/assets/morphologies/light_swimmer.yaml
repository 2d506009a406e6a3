# The paper's LightSwimmer: a twentieth of the standard swimmer's density.
name: light_swimmer
base: swimmer
description: Swimmer with density x0.05 (dynamics-mismatch imitator).
modify:
  density: 0.05

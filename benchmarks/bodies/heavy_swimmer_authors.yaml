# The heavy swimmer of the authors' code (FangchenLiu/SAIL), not the paper's appendix: density 1000 -> 3000 and
# twice the actuator gear. The paper's appendix (and xmorph's `heavy_swimmer`) says density x2.5 only. Run it in
# the suite with `xmorph --morphology-dir benchmarks/bodies suite mismatch --imitators heavy_swimmer_authors`.
name: heavy_swimmer_authors
base: swimmer
description: Swimmer with density x3 and gear x2 (the heavy swimmer of the authors' code).
modify:
  density: 3.0
  gear: 2.0

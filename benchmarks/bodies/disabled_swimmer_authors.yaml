# The disabled swimmer of the authors' code (FangchenLiu/SAIL), not the paper's appendix: the first segment
# (torso) 0.8x as long and the last (back) 1.2x. The paper's appendix (and xmorph's `disabled_swimmer`) says the
# first 0.7x. Run it in the suite with
# `xmorph --morphology-dir benchmarks/bodies suite mismatch --imitators disabled_swimmer_authors`.
name: disabled_swimmer_authors
base: swimmer
description: Swimmer with its first segment x0.8 and its last x1.2 (the disabled swimmer of the authors' code).
modify:
  segment_length: {torso: 0.8, back: 1.2}

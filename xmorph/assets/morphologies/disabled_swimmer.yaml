# The paper's DisabledSwimmer: the first segment 0.7x as long, the last 1.2x.
name: disabled_swimmer
base: swimmer
description: Swimmer with its first segment x0.7 and its last x1.2 (dynamics-mismatch imitator).
modify:
  segment_length: {torso: 0.7, back: 1.2}

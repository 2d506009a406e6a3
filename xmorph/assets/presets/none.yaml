# No preset: the paper's settings as SAILConfig's defaults give them (one body imitating itself).
description: the paper's settings, SAILConfig's defaults
fields: {}

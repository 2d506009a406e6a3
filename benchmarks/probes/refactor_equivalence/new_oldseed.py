import sys, runpy
import numpy as np, torch
from xmorph.rl.algorithm import OnPolicyAlgorithm
def rngs(self):
    s = self.config.seed, self.iteration
    return np.random.default_rng([s[0], 2, s[1]]), torch.Generator().manual_seed(int(np.random.SeedSequence([s[0], 3, s[1]]).generate_state(1)[0]))
OnPolicyAlgorithm._iteration_rngs = rngs
sys.argv = ["new.py"] + sys.argv[1:]
runpy.run_path("/work/equiv/new.py", run_name="__main__")

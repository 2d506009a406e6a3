"""The same runs as old.py on the refactored API."""
import sys, shutil
from pathlib import Path
import torch
torch.set_num_threads(1)
import xmorph
from xmorph.sail.algorithm import SAIL
from xmorph.baselines.gail import GAIL, BCGAIL
from xmorph.baselines.airl import AIRL
from xmorph.controller import GoalController
from xmorph.baselines.dense_ppo import PPO
from xmorph.assets import MORPHOLOGIES_DIR
out = Path(sys.argv[1]); shutil.rmtree(out, ignore_errors=True); out.mkdir(parents=True)
demos = sys.argv[2]
only = sys.argv[3:] or ["sail_point", "sail_ant", "sail_swimmer", "gail", "airl", "controller", "dense"]
if "sail_point" in only:
    SAIL(expert="point", imitator="point", maze="umaze", iterations=3, eval_every=3, eval_episodes=3,
         explore_steps=3000, pretrain_updates=200, inverse_pretrain_updates=200, predictor_epochs=5).learn(run_dir=out / "sail_point", progress=False)
if "sail_ant" in only:
    SAIL(expert="point", imitator="ant", maze="umaze", iterations=2, eval_every=2, eval_episodes=2,
         explore_steps=2000, predictor_epochs=5, controller=str(MORPHOLOGIES_DIR / "ant" / "controller.pt")).learn(run_dir=out / "sail_ant", progress=False)
if "sail_swimmer" in only:
    SAIL(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=demos, iterations=3, eval_every=3, eval_episodes=2,
         explore_steps=3000, pretrain_updates=200, inverse_pretrain_updates=200, predictor_epochs=5, pretrain_round_steps=1000,
         # the mismatch preset's values as the old code's "auto" resolved them
         ).learn(run_dir=out / "sail_swimmer", progress=False)
if "gail" in only:
    BCGAIL(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=demos, iterations=3, eval_every=3, eval_episodes=2, bc_updates=100).learn(run_dir=out / "gail", progress=False)
if "airl" in only:
    AIRL(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=demos, iterations=3, eval_every=3, eval_episodes=2).learn(run_dir=out / "airl", progress=False)
if "controller" in only:
    GoalController(morphology="point", iterations=3, eval_every=3, eval_episodes=3).learn(run_dir=out / "controller", progress=False)
if "dense" in only:
    PPO(morphology="point", iterations=3, eval_every=3, eval_episodes=3).learn(run_dir=out / "dense", progress=False)

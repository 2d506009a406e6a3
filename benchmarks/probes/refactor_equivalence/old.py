"""Reference runs of the pre-refactor code, for bit-equivalence of the refactored trainers."""
import sys, json, shutil, subprocess
from pathlib import Path
import torch
torch.set_num_threads(1)
import xmorph
from xmorph.sail.trainer import SAILConfig, train, CROSS_BODY_SUBGOALS
from xmorph.baselines.adversarial import AdversarialConfig, train_adversarial
from xmorph.goal_controller import ControllerConfig, train_controller
from xmorph.baselines.dense_ppo import DensePPOConfig, train_dense_ppo
out = Path(sys.argv[1]); shutil.rmtree(out, ignore_errors=True); out.mkdir(parents=True)
demos = sys.argv[2]
train(SAILConfig(expert="point", imitator="point", maze="umaze", iterations=3, eval_every=3, eval_episodes=3,
                 explore_steps=3000, pretrain_updates=200, inverse_pretrain_updates=200, predictor_epochs=5), out / "sail_point", progress=False)
train(SAILConfig(expert="point", imitator="ant", maze="umaze", iterations=2, eval_every=2, eval_episodes=2,
                 explore_steps=2000, predictor_epochs=5, controller="morphologies/ant/controller.pt", **CROSS_BODY_SUBGOALS), out / "sail_ant", progress=False)
train(SAILConfig(expert="swimmer", imitator="heavy_swimmer", maze=None, demos=demos, iterations=3, eval_every=3, eval_episodes=2,
                 explore_steps=3000, pretrain_updates=200, inverse_pretrain_updates=200, predictor_epochs=5, pretrain_round_steps=1000), out / "sail_swimmer", progress=False)
for m in ("gail", "airl"):
    train_adversarial(AdversarialConfig(method=m, expert="swimmer", imitator="heavy_swimmer", maze=None, demos=demos, iterations=3,
                      eval_every=3, eval_episodes=2, bc_init=(m == "gail"), bc_updates=100), out / m, progress=False)
train_controller(ControllerConfig(morphology="point", steps=3 * 4096, eval_every=3, eval_episodes=3), out / "controller", progress=False)
train_dense_ppo(DensePPOConfig(morphology="point", steps=3 * 2048, eval_every=3, eval_episodes=3), out / "dense", progress=False)

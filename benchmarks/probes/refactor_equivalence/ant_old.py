import sys, shutil
from pathlib import Path
import torch
torch.set_num_threads(1)
import xmorph
from xmorph.sail.trainer import SAILConfig, train
from xmorph.sail.ppo import PPOConfig
out = Path(sys.argv[1]); shutil.rmtree(out, ignore_errors=True); out.mkdir(parents=True)
train(SAILConfig(expert="ant", imitator="heavy_ant", maze=None, demos=sys.argv[2], iterations=2, eval_every=2, eval_episodes=2,
                 explore_steps=2000, pretrain_round_steps=1000, pretrain_updates=200, inverse_pretrain_updates=200,
                 predictor_epochs=5, sigma=0.1, ppo=PPOConfig(target_kl=0.02), torch_threads=1), out / "heavy_ant", progress=False)

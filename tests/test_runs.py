import csv
import json

import pytest
import torch
import yaml

from xmorph.errors import XmorphError
from xmorph.runs import Run, latest_checkpoint


def test_run_writes_config_metrics_and_checkpoints(tmp_path):
    run = Run(tmp_path / "r", {"imitator": "ant", "seed": 3})
    run.log(1, loss=0.5)
    run.log(2, loss=0.25, success_rate=0.1)  # a new column appears
    run.save_checkpoint({"weights": torch.ones(2)}, step=1)
    run.save_checkpoint({"weights": torch.zeros(2)}, step=2)
    run.close()
    assert yaml.safe_load((tmp_path / "r" / "config.yaml").read_text()) == {"imitator": "ant", "seed": 3}
    rows = [json.loads(x) for x in (tmp_path / "r" / "metrics.jsonl").read_text().splitlines()]
    assert rows == [{"step": 1, "loss": 0.5}, {"step": 2, "loss": 0.25, "success_rate": 0.1}]
    with open(tmp_path / "r" / "metrics.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["loss"] for r in table] == ["0.5", "0.25"] and table[1]["success_rate"] == "0.1"
    assert list((tmp_path / "r" / "tb").iterdir())  # TensorBoard event file
    assert latest_checkpoint(tmp_path / "r").name == "latest.pt"
    ckpt = Run(tmp_path / "r", resume=True).load_checkpoint()
    assert ckpt["step"] == 2 and torch.equal(ckpt["weights"], torch.zeros(2))
    assert not list((tmp_path / "r" / "checkpoints").glob(".*tmp"))


def test_keeps_only_recent_checkpoints(tmp_path):
    run = Run(tmp_path / "r", {}, tensorboard=False)
    for step in range(6):
        run.save_checkpoint({"x": step}, step=step, keep=2)
    names = sorted(p.name for p in (tmp_path / "r" / "checkpoints").glob("step_*.pt"))
    assert names == ["step_000000004.pt", "step_000000005.pt"]


def test_refuses_to_overwrite_and_resume_needs_config(tmp_path):
    Run(tmp_path / "r", {"a": 1}, tensorboard=False).log(0, x=1)
    with pytest.raises(XmorphError, match="already exists"):
        Run(tmp_path / "r", {"a": 2})
    with pytest.raises(XmorphError, match="no config.yaml"):
        Run(tmp_path / "empty", resume=True)
    resumed = Run(tmp_path / "r", resume=True, tensorboard=False)
    resumed.log(1, x=2)
    assert resumed.config == {"a": 1} and [m["x"] for m in resumed.metrics()] == [1, 2]

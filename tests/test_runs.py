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


def test_metrics_are_valid_json_and_a_torn_last_line_is_dropped(tmp_path):
    run = Run(tmp_path / "r", {}, tensorboard=False)
    with pytest.warns(UserWarning, match="written as null"):
        run.log(1, loss=float("nan"), other=float("inf"), fine=1.0)
    run.log(2, loss=0.5)
    lines = (tmp_path / "r" / "metrics.jsonl").read_text().splitlines()
    assert json.loads(lines[0]) == {"step": 1, "loss": None, "other": None, "fine": 1.0}  # strict JSON parses it
    with open(tmp_path / "r" / "metrics.jsonl", "a") as f:
        f.write('{"step": 3, "lo')  # power lost mid-write
    assert [r["step"] for r in Run(tmp_path / "r", resume=True, tensorboard=False).metrics()] == [1, 2]


def test_a_torn_latest_checkpoint_falls_back_to_the_newest_intact_one(tmp_path):
    run = Run(tmp_path / "r", {}, tensorboard=False)
    run.save_checkpoint({"x": 1}, step=1)
    run.save_checkpoint({"x": 2}, step=2)
    latest = tmp_path / "r" / "checkpoints" / "latest.pt"
    latest.unlink()  # latest.pt and step_2 are one file (a hard link): tear a copy of it instead
    latest.write_bytes((tmp_path / "r" / "checkpoints" / "step_000000002.pt").read_bytes()[:50])
    (tmp_path / "r" / "checkpoints" / "step_000000002.pt").write_bytes(b"torn")
    with pytest.warns(UserWarning, match="unreadable"):
        state = Run(tmp_path / "r", resume=True, tensorboard=False).load_checkpoint()
    assert state["x"] == 1


def test_a_second_writer_is_refused_with_the_holders_pid(tmp_path):
    import os

    first = Run(tmp_path / "r", {"method": "sail"}, tensorboard=False)
    first.lock()
    second = Run(tmp_path / "r", resume=True, tensorboard=False)
    with pytest.raises(XmorphError, match=f"in use by process {os.getpid()}"):
        second.lock()
    first.close()
    second.lock()  # released with the first run
    second.close()


def test_a_training_that_failed_before_its_first_checkpoint_does_not_block_a_rerun(tmp_path):
    Run(tmp_path / "r", {"method": "sail", "seed": 0}, tensorboard=False).close()  # died at start-up
    rerun = Run(tmp_path / "r", {"method": "sail", "seed": 1}, tensorboard=False)
    assert rerun.config["seed"] == 1
    rerun.save_checkpoint({"x": 1}, step=1)
    with pytest.raises(XmorphError, match="already exists"):  # a run with a checkpoint is kept
        Run(tmp_path / "r", {"method": "sail"}, tensorboard=False)
    Run(tmp_path / "eval", {"command": "evaluate"}, tensorboard=False).log(0, x=1)
    with pytest.raises(XmorphError, match="already exists"):  # and so is a folder that is not a training run's
        Run(tmp_path / "eval", {"method": "sail"}, tensorboard=False)
    (tmp_path / "file").write_text("x")
    with pytest.raises(XmorphError, match="is a file"):
        Run(tmp_path / "file", {})


def test_tensorboard_curves_are_over_env_steps(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = Run(tmp_path / "r", {})
    run.log(1, env_steps=2048, loss=0.5)
    run.log(2, env_steps=4096, loss=0.25)
    run.log(3, loss=0.125)  # a row without env steps stays at its step
    run.close()
    events = EventAccumulator(str(tmp_path / "r" / "tb"))
    events.Reload()
    assert [(e.step, e.value) for e in events.Scalars("loss")] == [(2048, 0.5), (4096, 0.25), (3, 0.125)]
    assert "env_steps" not in events.Tags()["scalars"]

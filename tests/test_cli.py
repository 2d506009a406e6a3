import json
import os
import subprocess
import sys

import pytest
import yaml

DATA = __import__("pathlib").Path(__file__).parent / "data"


def test_lists(cli):
    code, out, _ = cli("morphologies", "list")
    assert code == 0 and "point" in out and "ant" in out
    code, out, _ = cli("mazes", "list")
    assert code == 0 and all(m in out for m in ("umaze", "medium", "large"))


def test_show(cli):
    code, out, _ = cli("morphologies", "show", "ant")
    assert code == 0 and "control_hz: 20.0" in out and "action_dim: 8" in out
    code, out, _ = cli("mazes", "show", "umaze")
    assert code == 0 and "#S..#" in out and "#G..#" in out


def test_user_morphology_dir_flag(cli):
    code, out, _ = cli("--morphology-dir", str(DATA), "morphologies", "show", "long_leg_ant")
    assert code == 0 and "base: ant" in out and "length" in out


@pytest.mark.parametrize("argv, message", [
    (["morphologies", "show", "octopus"], "unknown morphology 'octopus'; registered morphologies:"),
    (["mazes", "show", "labyrinth"], "unknown maze 'labyrinth'; registered mazes: arena, large, medium"),
    (["train", "--imitator", "octopus"], "unknown morphology 'octopus'"),
    (["demos", "--expert", "point", "--maze", "nowhere", "--out", "x"], "unknown maze 'nowhere'"),
    (["evaluate", "no/such/thing", "--episodes", "1"], "no policy 'no/such/thing'"),
    (["--morphology-dir", "/no/such/dir", "morphologies", "list"], "does not exist"),
])
def test_bad_input_is_one_line_and_exit_2(cli, argv, message):
    code, out, err = cli(*argv)
    assert code == 2 and message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_malformed_yaml_via_cli_names_file_and_field(cli, tmp_path):
    (tmp_path / "bad.yaml").write_text("name: t_cli_bad\nbase: ant\nmodify: {gear: {hip_9: 2}}\n")
    code, _, err = cli("--morphology-dir", str(tmp_path), "morphologies", "list")
    assert code == 2 and "bad.yaml" in err and "'modify.gear.hip_9'" in err


def test_broken_mjcf_via_cli_says_it_does_not_compile(cli, tmp_path):
    (tmp_path / "b.xml").write_text('<mujoco><worldbody><body><geom size=".1"/></body></worldbody>'
                                    '<actuator><motor joint="nope"/></actuator></mujoco>')
    (tmp_path / "b.yaml").write_text("name: t_cli_broken\nmjcf: b.xml\n")
    code, _, err = cli("--morphology-dir", str(tmp_path), "morphologies", "show", "t_cli_broken")
    assert code == 2 and "does not compile" in err and "Traceback" not in err


@pytest.mark.parametrize("adapt", [True, False])
def test_cross_morphology_train_without_a_controller_gets_one_first(cli, tmp_path, adapt):
    """A body with no shipped goal-conditioned controller: `xmorph train` says so, adapts its base body's
    controller to it (or, with `controller_adapt_steps=0`, trains one from scratch), then uses it."""
    import torch

    import xmorph
    from xmorph.controller import shipped_controller
    from xmorph.rl.policy import load_policy_module

    xmorph.register_morphology(name="t_bare_ant", base="ant")  # registered in Python: nothing shipped beside it
    train = ("train", "--expert", "point", "--imitator", "t_bare_ant", "--controller-steps", "512",
             "--set", f"controller_adapt_steps={4096 if adapt else 0}", "--set", "explore_steps=500",
             "--set", "eval_episodes=2", "--iterations", "0", "--num-demos", "2", "--runs-dir", str(tmp_path))
    code, out, err = cli(*train, "--name", "r")
    assert code == 0, err
    assert "no controller is shipped with 't_bare_ant'" in out
    assert ("adapting the ant controller to it (4096 env steps)" in out) == adapt
    assert ("the ant controller walking t_bare_ant at each gain (0.70: falls" in out) == adapt
    assert ("training one (512 env steps)" in out) == (not adapt)
    ctl = tmp_path / "controller-t_bare_ant-s0" / "checkpoints" / "latest.pt"
    assert ctl.is_file() and f"using the t_bare_ant controller {ctl}" in out
    config = yaml.safe_load((tmp_path / "controller-t_bare_ant-s0" / "config.yaml").read_text())
    assert config["morphology"] == "t_bare_ant"
    assert config["init_from"] == (str(shipped_controller("ant")) if adapt else None)
    assert (config["action_gain"] in (0.7, 0.525, 0.35, 0.245)) == adapt  # the gain calibrated on the body
    assert config["flip_penalty"] == (10.0 if adapt else 2.0)  # the adaptation's own, not the ant's last stage's
    # the adaptation keeps the ant's last stage's value network (its record predates `value_hidden`: as wide as
    # the policy); a controller from scratch takes the default
    assert config["value_hidden"] == (None if adapt else [64, 64])
    assert config["ppo"]["minibatch_size"] == (256 if adapt else 512)  # likewise PPO's minibatches
    calibration = tmp_path / "r" / "controller_gain_calibration.json"
    assert calibration.is_file() == adapt
    if adapt:
        assert len(json.loads(calibration.read_text())["measured"]) == 4
    assert (tmp_path / "r" / "checkpoints" / "pretrained.pt").is_file()
    # the same seed again, finding the controller there already, is the same run
    code, out, err = cli(*train, "--name", "again")
    assert code == 0, err
    assert "no controller is shipped" in out and "resuming" in out
    first, again = (load_policy_module(tmp_path / name / "checkpoints" / "pretrained.pt").state_dict()
                    for name in ("r", "again"))
    assert first.keys() == again.keys() and all(torch.equal(first[k], again[k]) for k in first)


def test_train_with_a_missing_controller_file_is_a_clear_error(cli, tmp_path):
    code, _, err = cli("train", "--expert", "point", "--imitator", "ant", "--controller", str(tmp_path / "no.pt"),
                       "--num-demos", "1", "--runs-dir", str(tmp_path))
    assert code == 2 and "no.pt" in err and "Traceback" not in err


def test_main_command_runs_as_a_user_runs_it():
    """`xmorph train --help` from a shell, as the README's first command is: the entry point itself works."""
    proc = subprocess.run([sys.executable, "-m", "xmorph.cli", "train", "--help"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and "--imitator" in proc.stdout


def test_a_listing_into_a_closed_pipe_stops_quietly():
    """`xmorph morphologies list | head -1`: the reader has gone before the listing ends; no traceback."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader has gone: every write fails
    proc = subprocess.run([sys.executable, "-m", "xmorph.cli", "morphologies", "list"], stdout=write_end,
                          stderr=subprocess.PIPE, text=True, timeout=120)
    os.close(write_end)
    assert proc.returncode == 141 and "Traceback" not in proc.stderr, proc.stderr


def test_demos_then_evaluate(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("demos", "--expert", "point", "--maze", "umaze", "-n", "5", "--out", "demos")
    assert code == 0, err
    assert "wrote 5 demonstrations" in out
    from xmorph.demos import load_demos

    assert len(load_demos(tmp_path / "demos")) == 5
    code, out, err = cli("evaluate", "expert:point", "--maze", "medium", "--episodes", "5", "--out", "ev")
    assert code == 0, err
    report = json.loads((tmp_path / "ev" / "evaluation.json").read_text())
    assert report["success_rate"] == 1.0 and report["episodes"] == 5 and len(report["success_ci95"]) == 2
    assert report["maze"] == "medium" and (tmp_path / "ev" / "trajectories.png").is_file()
    assert (tmp_path / "ev" / "config.yaml").is_file() and (tmp_path / "ev" / "metrics.csv").is_file()


def test_evaluate_a_run_folder_uses_its_config(cli, tmp_path):
    from xmorph.rl.policy import GaussianMLPPolicy, policy_entry
    from xmorph.runs import Run

    run = Run(tmp_path / "run", {"imitator": "point", "maze": "umaze"}, tensorboard=False)
    run.save_checkpoint({"policy": policy_entry(GaussianMLPPolicy(8, 2, hidden=(16,)))}, step=7)
    code, out, err = cli("evaluate", str(tmp_path / "run"), "--episodes", "2")
    assert code == 0, err
    report = json.loads((tmp_path / "run" / "evaluation.json").read_text())
    assert report["morphology"] == "point" and report["episodes"] == 2


@pytest.mark.parametrize("argv, message", [
    (["--set", "kl_coeff=0.1"], "kl_coeff: not a field of sail; did you mean 'kl_coef'?"),
    (["--set", "ppo.lr=abc"], "ppo.lr: must be a number, got 'abc'"),
    (["--set", "hidden=wide"], "hidden: must be a list of integers, got 'wide'"),
    (["--set", "ppo.lrr=1"], "did you mean 'ppo.lr'?"),
    (["--config", "nosuch"], "unknown preset 'nosuch'; known: cross_body, mismatch_body, none"),
    (["--method", "gail", "--beta", "0.1"], "the ablation flags are SAIL's, not gail's"),
    (["--iterations", "-1"], "iterations must be >= 0"),
    (["--method", "bc", "--set", "kl_coef=1"], "kl_coef: not a field of bc"),
])
def test_a_bad_training_field_is_one_line_exit_2_and_leaves_no_run_folder(cli, tmp_path, argv, message):
    code, _, err = cli("train", "--expert", "point", "--imitator", "point", "--runs-dir", str(tmp_path / "runs"),
                       *argv)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "runs").exists()


def test_data_refused_at_start_up_is_one_line_exit_2_and_leaves_no_run_folder(cli, tmp_path):
    """A dataset of another maze is found out only once the run has its folder: the folder goes again."""
    code, _, err = cli("demos", "--expert", "point", "--maze", "medium", "-n", "1", "--out", str(tmp_path / "d"))
    assert code == 0, err
    dataset = next(p.parent for p in (tmp_path / "d").rglob("data") if p.is_dir())
    code, _, err = cli("train", "--expert", "point", "--imitator", "point", "--maze", "umaze", "--demos",
                       str(dataset), "--runs-dir", str(tmp_path / "runs"))
    assert code == 2 and "not in xmorph/PointMaze-UMaze-v0" in err, err
    assert list((tmp_path / "runs").iterdir()) == []


def test_an_output_that_cannot_be_written_is_one_line_and_exit_2(cli, tmp_path):
    (tmp_path / "file").write_text("x")
    for argv in (["demos", "--expert", "point", "-n", "1", "--out", str(tmp_path / "file")],
                 ["demos", "--expert", "point", "-n", "1", "--out", "/proc/xmorph-demos"],
                 ["evaluate", "random", "--episodes", "1", "--out", str(tmp_path / "file")]):
        code, _, err = cli(*argv)
        assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, (argv, err)


def test_a_policy_of_another_body_is_refused_naming_the_body_it_was_trained_for(cli, tmp_path):
    from xmorph.rl.policy import GaussianMLPPolicy, policy_entry
    from xmorph.runs import Run

    run = Run(tmp_path / "run", {"imitator": "point", "maze": "umaze"}, tensorboard=False)
    run.save_checkpoint({"policy": policy_entry(GaussianMLPPolicy(8, 2, hidden=(16,)))}, step=1)
    code, _, err = cli("evaluate", str(tmp_path / "run"), "--morphology", "ant", "--episodes", "1")
    assert code == 2 and "reads 8 inputs, the 'ant' body gives 31: it was trained for 'point'" in err, err


def test_a_saved_policy_is_evaluated_on_the_body_and_maze_it_was_trained_for(cli, tmp_path):
    """No --morphology: `save_policy` keeps the run's config, and evaluate reads the body and maze from it."""
    import json

    from xmorph.rl.policy import GaussianMLPPolicy, save_policy

    path = save_policy(GaussianMLPPolicy(31, 8, hidden=(16,), cell_size=4.0), tmp_path / "ant.pt",
                       config={"method": "sail", "imitator": "ant", "maze": "medium"})
    code, out, err = cli("evaluate", str(path), "--episodes", "1", "--out", str(tmp_path / "eval"))
    assert code == 0, err
    report = json.loads((tmp_path / "eval" / "evaluation.json").read_text())
    assert (report["morphology"], report["maze"]) == ("ant", "medium")


def test_version(cli, capsys):
    import xmorph

    with pytest.raises(SystemExit) as stop:
        cli("--version")
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"xmorph {xmorph.__version__}"


def test_every_option_with_a_default_shows_it_in_its_help():
    """argparse's formatter prints an option's default only beside a help text: every option with a default has
    one, so every --help shows what a user gets without the option."""
    import argparse

    from xmorph.cli import build_parser

    missing = []

    def walk(parser: argparse.ArgumentParser, prefix: str) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, f"{prefix} {name}")
            elif (action.option_strings and action.default not in (None, argparse.SUPPRESS)
                  and not isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction))
                  and not action.help):
                missing.append(f"{prefix} {action.option_strings[0]}")

    walk(build_parser(), "xmorph")
    assert missing == []
    assert "(default: 2000000)" in subprocess.run([sys.executable, "-m", "xmorph.cli", "controller", "train", "--help"],
                                                  capture_output=True, text=True, timeout=120).stdout


def test_a_body_that_cannot_walk_a_maze_is_refused_before_anything_trains(cli, tmp_path):
    """Hopper's root slides along x and z: in a maze its 'y' would be its height. One line, exit 2, no run."""
    code, _, err = cli("train", "--expert", "point", "--imitator", "hopper", "--maze", "umaze", "--num-demos", "1",
                       "--runs-dir", str(tmp_path))
    assert code == 2 and "'hopper' cannot walk a maze" in err and "rootz" in err and "Traceback" not in err
    assert not any(p.name.startswith("controller-") for p in tmp_path.iterdir())

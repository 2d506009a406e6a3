"""Experiments (`xmorph suite`) as Ray tasks, end to end at a tiny budget (a local Ray instance, two cells)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml


def test_two_cell_mismatch_suite_on_local_ray_and_resume(cli, tmp_path):
    """A tiny swimmer expert (on normalised observations, as the committed one), then SAIL and BC for the light
    swimmer as two Ray tasks: the table has both rows with the expert's return and the paper's figure; run again,
    the finished cells are not retrained."""
    code, _, err = cli("expert", "train", "--morphology", "swimmer", "--algo", "ppo", "--steps", "256",
                       "--normalize-observations", "--out", str(tmp_path / "experts" / "swimmer"))
    assert code == 0, err
    argv = ["suite", "mismatch", "--out", str(tmp_path / "suite"), "--experts-dir", str(tmp_path / "experts"),
            "--imitators", "light_swimmer", "--methods", "sail", "bc", "--steps", "512",
            "--steps-per-iteration", "256", "--num-demos", "2", "--eval-episodes", "1",
            "--set", "explore_steps=256", "--set", "inverse_pretrain_updates=10", "--set", "pretrain_updates=10",
            "--set", "predictor_epochs=2", "--set", "updates=50", "--set", "hidden=[16]", "--set", "eval_every=100",
            "--set", "eval_episodes=1", "--set", "ppo.target_kl=0.05", "--num-cpus", "1"]
    code, out, err = cli(*argv)
    assert code == 0, err
    table = json.loads((tmp_path / "suite" / "mismatch.json").read_text())
    rows = {r["method"]: r for r in table["rows"]}
    assert set(rows) == {"sail", "bc"} and table["steps_per_cell"] == 512
    assert table["machine"]["cpus"] and table["commit"] and table["groups"][0]["methods"] == ["sail", "bc"]
    assert {c["name"] for c in table["cells"]} == {"light_swimmer-sail-d2-s0", "light_swimmer-bc-d2-s0"}
    sail_config = (tmp_path / "suite" / "cells" / "light_swimmer-sail-d2-s0" / "config.yaml").read_text()
    assert "target_kl: 0.05" in sail_config and "kl_coef: 0.1" in sail_config  # a mismatch body's lambda
    assert all(np.isfinite(r["mean_return"]) and r["paper_sail_percent_of_expert"] == pytest.approx(102.9, abs=0.1)
               for r in rows.values())
    as_is = json.loads((tmp_path / "suite" / "expert_as_is" / "light_swimmer.json").read_text())["mean_return"]
    assert all(r["expert_as_is_return"] == as_is for r in rows.values()) and np.isfinite(as_is)
    assert "expert as is" in (tmp_path / "suite" / "mismatch.md").read_text()
    lengths = {name: json.loads((tmp_path / "suite" / "cells" / f"light_swimmer-{name}-d2-s0" / "result.json")
                                .read_text())["evaluation"]["mean_length"] for name in rows}
    assert all(rows[name]["mean_episode_length"] == lengths[name] > 0 for name in rows)
    # a swimmer's episodes run to the time limit, and it has no upright part to flip
    assert all(r["ended_early_percent"] == 0.0 and r["flipped_percent"] is None for r in rows.values())
    done = tmp_path / "suite" / "cells" / "light_swimmer-sail-d2-s0" / "result.json"
    stamp = done.stat().st_mtime_ns
    code, _, err = cli(*argv)
    assert code == 0, err
    assert done.stat().st_mtime_ns == stamp  # finished cells are kept, not rerun
    assert (tmp_path / "suite" / "mismatch.md").read_text().count("light_swimmer") == 2


def test_a_tiny_standard_suite_end_to_end(cli, tmp_path):
    """The standard benchmark (`xmorph suite standard`) at a tiny budget: the swimmer imitating its own expert
    with SAIL and BC from 2 and 3 demonstrations (one dataset per count), SAIL's init scored beside its final
    policy, the paper's figure beside each row."""
    code, _, err = cli("expert", "train", "--morphology", "swimmer", "--algo", "ppo", "--steps", "256",
                       "--out", str(tmp_path / "experts" / "swimmer"))
    assert code == 0, err
    spec = tmp_path / "standard.yaml"
    spec.write_text(yaml.safe_dump({"demos": "expert", "methods": ["sail", "bc"], "score_init": True,
                                    "seeds": [0], "steps": 512, "steps_per_iteration": 256, "eval_episodes": 1,
                                    "groups": [{"imitators": ["swimmer"], "num_demos": 2},
                                               {"imitators": ["swimmer"], "num_demos": 3}]}))
    code, out, err = cli("suite", str(spec), "--out", str(tmp_path / "suite"), "--experts-dir",
                         str(tmp_path / "experts"), "--num-cpus", "1",
                         "--set", "explore_steps=256", "--set", "inverse_pretrain_updates=10",
                         "--set", "pretrain_updates=10", "--set", "predictor_epochs=2", "--set", "updates=20",
                         "--set", "hidden=[16]", "--set", "eval_every=100", "--set", "eval_episodes=1")
    assert code == 0, err
    summary = json.loads((tmp_path / "suite" / "standard.json").read_text())
    rows = {(r["num_demos"], r["method"]): r for r in summary["rows"]}
    assert set(rows) == {(n, m) for n in (2, 3) for m in ("sail", "sail_init", "bc")}
    assert {c["name"] for c in summary["cells"]} == {f"swimmer-{m}-d{n}-s0" for n in (2, 3) for m in ("sail", "bc")}
    assert all(np.isfinite(r["mean_return"]) and r["paper_return"] is None for r in rows.values())  # 2, 3: no figure
    sail = next(c for c in summary["cells"] if c["name"] == "swimmer-sail-d2-s0")
    assert sail["init_evaluation"]["mean_return"] == rows[(2, "sail_init")]["mean_return"]
    assert sail["config"]["num_demos"] == 2  # the resolved config says how many demonstrations it learnt from
    assert all(c["train_seconds"] > 0 for c in summary["cells"])  # BC, offline, by its learn()'s wall clock
    assert (tmp_path / "suite" / "demos" / "xmorph" / "swimmer-expert-3-v0").is_dir()
    assert "| swimmer | 2 | sail_init |" in out


def test_the_standard_table_puts_the_papers_figure_beside_each_row():
    from xmorph.suite import standard_table

    cell = lambda method, ret, init=None: {"method": method, "variant": "", "config": {  # noqa: E731
        "imitator": "hopper", "expert": "hopper", "demos": "/x/xmorph/hopper-expert-10-v0"},
        "evaluation": {"mean_return": ret}, **({"init_evaluation": {"mean_return": init}} if init else {})}
    _, table = standard_table([cell("sail", 3000.0, 2000.0), cell("sail", 3200.0, 2200.0), cell("bc", 1000.0)],
                              {"hopper": 3500.0})
    rows = {r["method"]: r for r in table["rows"]}
    assert rows["sail"]["mean_return"] == 3100.0 and rows["sail"]["seeds"] == 2
    assert rows["sail"]["paper_return"] == 3539.56 and rows["sail_init"]["paper_return"] == 3412.58
    assert rows["bc"]["paper_return"] == 1318.76 and round(rows["bc"]["percent_of_expert"], 1) == 28.6


def test_a_users_body_joins_the_mismatch_suite_from_its_yaml_folder(cli, tmp_path, random_flat_dataset):
    """A body of one's own built on the swimmer (a YAML in a --morphology-dir folder) runs as a Ray cell against
    the swimmer's expert; its row has no paper figure. A body with no base is refused before anything runs."""
    import xmorph
    from xmorph.suite import expert_body

    bodies = tmp_path / "bodies"
    bodies.mkdir()
    (bodies / "stiff.yaml").write_text("name: t_suite_stiff_swimmer\nbase: light_swimmer\nmodify: {gear: 2.0}\n")
    code, _, err = cli("expert", "train", "--morphology", "swimmer", "--algo", "ppo", "--steps", "256",
                       "--out", str(tmp_path / "experts" / "swimmer"))
    assert code == 0, err
    argv = ["--morphology-dir", str(bodies), "suite", "mismatch", "--out", str(tmp_path / "suite"),
            "--experts-dir", str(tmp_path / "experts"), "--methods", "bc", "--num-demos", "1",
            "--eval-episodes", "1", "--set", "updates=5", "--set", "hidden=[16]", "--num-cpus", "1"]
    code, _, err = cli(*argv, "--imitators", "t_suite_stiff_swimmer")
    assert code == 0, err
    assert expert_body("t_suite_stiff_swimmer") == "swimmer"
    (row,) = json.loads((tmp_path / "suite" / "mismatch.json").read_text())["rows"]
    assert row["imitator"] == "t_suite_stiff_swimmer" and row["paper_sail_percent_of_expert"] is None
    assert np.isfinite(row["mean_return"]) and "| - |" in (tmp_path / "suite" / "mismatch.md").read_text()
    code, _, err = cli(*argv, "--imitators", "point")
    assert code == 2 and "'point' has no base body" in err
    xmorph.register_morphology(name="t_suite_python_swimmer", base="swimmer", modify={"density": 2.0})
    code, _, err = cli(*argv, "--imitators", "t_suite_python_swimmer")
    assert code == 2 and "registered by a Python call" in err


def test_suite_without_an_expert_says_how_to_get_one(cli, tmp_path):
    code, _, err = cli("suite", "mismatch", "--out", str(tmp_path / "s"), "--experts-dir", str(tmp_path),
                       "--imitators", "heavy_ant", "--methods", "bc")
    assert code == 2 and "xmorph expert train --morphology ant" in err


def test_experiment_cells_cover_the_grid_and_groups_are_told_apart_by_label():
    from xmorph.errors import XmorphError
    from xmorph.suite import experiment_cells, experiment_groups, load_experiment

    spec = {"methods": ["sail"], "expert": "point", "imitators": ["point"], "seeds": [0, 1],
            "grid": {"beta": [0.01, 0.1], "sigma": [0.1, 0.2]}}
    cells = experiment_cells(experiment_groups(load_experiment(spec)))
    assert len(cells) == 8 and len({c.name for c in cells}) == 8
    assert cells[0].name == "point-sail-beta=0.01-sigma=0.1-s0" and cells[0].variant == "beta=0.01-sigma=0.1"
    assert cells[0].config == {"imitator": "point", "seed": 0, "expert": "point", "steps_per_iteration": 2048,
                               "beta": 0.01, "sigma": 0.1}
    # groups override the experiment's keys; `set` merges, nested fields in either spelling
    spec = {"methods": ["sail"], "imitators": ["ant"], "mazes": ["umaze"], "steps": 4096, "set": {"ppo.lr": 1e-4},
            "groups": [{"label": "a"}, {"label": "b", "mazes": ["medium"], "set": {"ppo": {"target_kl": 0.02}}}]}
    a, b = experiment_cells(experiment_groups(load_experiment(spec), {"seeds": [3]}))
    assert (a.name, b.name) == ("ant-umaze-sail-a-s3", "ant-medium-sail-b-s3")
    assert a.config["iterations"] == 2 and b.config["ppo"] == {"lr": 1e-4, "target_kl": 0.02}
    with pytest.raises(XmorphError, match="two cells are named"):
        experiment_cells(experiment_groups(load_experiment({**spec, "groups": [{}, {"set": {"beta": 0.1}}]})))
    # a budget on the command line replaces a group's of either kind; plain PPO's body is its `morphology`
    spec = {"mazes": ["umaze"], "imitators": ["ant"], "groups": [{"label": "p", "methods": ["ppo"], "steps": 10**6},
                                                                 {"label": "s", "methods": ["sail"], "iterations": 9}]}
    ppo, sail = experiment_cells(experiment_groups(load_experiment(spec), {"iterations": 2}))
    assert ppo.config["iterations"] == sail.config["iterations"] == 2
    assert ppo.config["morphology"] == "ant" and "imitator" not in ppo.config and sail.config["imitator"] == "ant"
    with pytest.raises(XmorphError, match="unknown key 'seed'"):
        load_experiment({"imitators": ["ant"], "seed": 0})
    with pytest.raises(XmorphError, match="unknown experiment 'nope'.*mismatch"):
        load_experiment("nope")


def test_one_table_of_an_experiment_is_its_groups_of_one_label():
    from xmorph.errors import XmorphError
    from xmorph.suite import experiment_cells, experiment_groups, load_experiment, select_groups

    ablations = load_experiment("benchmarks/experiments/standard_ablations.yaml")
    demos = {(body, 50): f"xmorph/{body}-expert-50-v0" for body in ("half_cheetah", "hopper")}
    cells = experiment_cells(experiment_groups(select_groups(ablations, ["table4"])), demos)
    assert {c.method for c in cells} == {"bc"} and len(cells) == 8
    assert {c.config["vae_beta"] for c in cells} == {0.1, 0.01, 0.001, None}
    with pytest.raises(XmorphError, match="no group labelled 'table5'.*table4, table3"):
        select_groups(ablations, ["table5"])


def test_one_value_of_a_grid_runs_only_its_cells():
    from xmorph.errors import XmorphError
    from xmorph.suite import experiment_cells, experiment_groups, load_experiment, select_grid, select_groups

    ablations = load_experiment("benchmarks/experiments/standard_ablations.yaml")
    demos = {(body, 50): f"xmorph/{body}-expert-50-v0" for body in ("half_cheetah", "hopper")}
    table4 = select_groups(ablations, ["table4"])
    cells = experiment_cells(experiment_groups(select_grid(table4, {"vae_beta": None})), demos)
    assert {c.config["vae_beta"] for c in cells} == {None} and len(cells) == 2
    whole = {c.name: c for c in experiment_cells(experiment_groups(table4), demos)}
    assert all(whole[c.name].config == c.config for c in cells)  # the same cells as in the whole grid
    two = experiment_cells(experiment_groups(select_grid(table4, {"vae_beta": [0.1, 0.01]})), demos)
    assert {c.config["vae_beta"] for c in two} == {0.1, 0.01} and len(two) == 4
    with pytest.raises(XmorphError, match="no grid holds 'kl_coef'.*beta, vae_beta"):
        select_grid(ablations, {"kl_coef": 0.5})


def test_a_partial_ppo_override_keeps_each_methods_own_defaults():
    """`--set ppo.target_kl=...` reaches every method's PPO without resetting, e.g., GAIL's kl_coef 0."""
    from xmorph.baselines.adversarial import AdversarialConfig
    from xmorph.config import parse_overrides
    from xmorph.methods import for_method
    from xmorph.sail.algorithm import SAILConfig

    overrides = parse_overrides(["ppo.target_kl=0.03", "ppo.lr=1e-4", "beta=0.1"])
    assert overrides == {"ppo": {"target_kl": 0.03, "lr": 1e-4}, "beta": 0.1}
    gail = AdversarialConfig.from_dict({"expert": "swimmer", "imitator": "light_swimmer",
                                        **for_method("gail", overrides)})
    sail = SAILConfig.from_dict(overrides)
    assert gail.ppo.kl_coef == 0.0 and gail.ppo.target_kl == 0.03 and gail.ppo.lr == 1e-4
    assert sail.ppo.kl_coef == 1.0 and sail.ppo.target_kl == 0.03 and sail.beta == 0.1


def test_the_mismatch_table_says_how_episodes_failed_where_cells_recorded_it():
    from xmorph.suite import mismatch_table

    def result(seed, evaluation):
        return {"config": {"imitator": "heavy_ant", "seed": seed}, "method": "sail", "evaluation": evaluation}

    new = {"mean_return": 100.0, "mean_length": 900.0, "terminated_rate": 0.25, "flip_rate": 0.5}
    old = {"mean_return": 200.0, "mean_length": 1000.0}  # a cell evaluated before the failures were recorded
    markdown, table = mismatch_table([result(0, new), result(1, {**new, "terminated_rate": 0.75})], {"ant": 1000.0})
    assert table["rows"][0]["ended_early_percent"] == 50.0 and table["rows"][0]["flipped_percent"] == 50.0
    assert "| 50% / 50% |" in markdown
    markdown, table = mismatch_table([result(0, new), result(1, old)], {"ant": 1000.0})
    assert table["rows"][0]["ended_early_percent"] is None and "| - / - |" in markdown


def test_mismatch_summary_targets_need_every_baseline_beaten():
    from benchmarks.tables import mismatch_targets as targets

    def row(body, method, ret):
        return {"imitator": body, "method": method, "mean_return": ret, "percent_of_expert": ret,
                "paper_sail_percent_of_expert": 86.0}

    rows = [row("heavy_swimmer", "sail", 90.0), row("heavy_swimmer", "bc", 50.0), row("heavy_swimmer", "gail", 95.0),
            row("heavy_swimmer", "airl", 10.0), row("light_swimmer", "sail", 80.0), row("light_swimmer", "bc", 20.0)]
    heavy, light = targets(rows)
    assert heavy["reaches_paper_percent"] and not heavy["beats_all_baselines"]
    assert heavy["best_baseline"] == "gail"
    # light lacks GAIL and AIRL rows: not counted as beaten
    assert not light["reaches_paper_percent"] and not light["beats_all_baselines"]


def test_a_bc_cell_is_the_same_whatever_torch_drew_before(tmp_path, random_flat_dataset):
    """Seeds fixed end to end: a BC cell's policy (initial weights included) depends on its seed only."""
    import torch

    from xmorph.baselines.bc import BC
    from xmorph.rl.policy import load_policy_module

    folder = random_flat_dataset("swimmer", steps=20)
    config = {"expert": "swimmer", "imitator": "light_swimmer", "maze": None, "demos": str(folder), "seed": 3,
              "updates": 5, "hidden": [16], "eval_episodes": 1}
    weights = []
    for k in range(2):
        torch.manual_seed(100 + k)  # whatever ran before in the worker process
        BC(config).learn(run_dir=tmp_path / f"cell{k}", progress=False)
        weights.append(load_policy_module(tmp_path / f"cell{k}" / "checkpoints" / "latest.pt").state_dict())
    for name, value in weights[0].items():
        torch.testing.assert_close(value, weights[1][name], msg=name)


def test_a_failing_cell_does_not_stop_the_others(tmp_path, random_flat_dataset, capsys):
    """One cell raises; the other still runs to its result, and the suite then says which cell failed. While no
    cell has ended, a line every `heartbeat` seconds says so."""
    from xmorph.suite import Cell, run_cells

    config = {"expert": "swimmer", "imitator": "light_swimmer", "maze": None,
              "demos": str(random_flat_dataset("swimmer", steps=20)), "seed": 0, "updates": 5, "hidden": [16]}
    cells = [Cell("broken", "no_such_method"), Cell("fine", "bc", config, eval_episodes=1)]
    from xmorph.errors import XmorphError

    with pytest.raises(XmorphError, match=r"1 of 2 cells failed \(broken\).*unknown method"):
        run_cells(cells, tmp_path / "cells", num_cpus=1, heartbeat=0.1)
    assert (tmp_path / "cells" / "fine" / "result.json").is_file()
    assert "[0/2 cells, 0:00:00 elapsed] " in capsys.readouterr().out  # Ray takes longer to start a worker


def _tiny_sail_cell(demos, iterations: int, **changes):
    from xmorph.suite import Cell

    config = {"expert": "swimmer", "imitator": "light_swimmer", "maze": None, "demos": str(demos), "seed": 0,
              "iterations": iterations, "steps_per_iteration": 64, "explore": "random", "explore_steps": 128,
              "predictor_epochs": 1, "inverse_pretrain_updates": 5, "pretrain_updates": 5, "inverse_updates": 5,
              "eval_every": 100, "eval_episodes": 1, "hidden": [16], "value_warmup": 0, **changes}
    return Cell("light_swimmer-sail-s0", "sail", config, eval_episodes=1)


def test_a_larger_budget_extends_finished_cells_and_other_settings_are_refused(tmp_path, random_flat_dataset):
    """A finished cell asked for again with more iterations resumes its run to the new budget, and ends where a run
    of that budget from scratch ends; a changed setting or a smaller budget is an error, not the old result."""
    import torch

    from xmorph.errors import XmorphError
    from xmorph.rl.policy import load_policy_module
    from xmorph.suite import run_cell

    demos = random_flat_dataset("swimmer", steps=20)
    first = run_cell(_tiny_sail_cell(demos, 1), tmp_path / "extended")
    extended = run_cell(_tiny_sail_cell(demos, 2), tmp_path / "extended")
    fresh = run_cell(_tiny_sail_cell(demos, 2), tmp_path / "fresh")
    folder = tmp_path / "extended" / "light_swimmer-sail-s0"
    assert [json.loads(line)["step"] for line in (folder / "metrics.jsonl").read_text().splitlines()] == [0, 1, 2]
    assert extended["evaluation"] == fresh["evaluation"] != first["evaluation"]
    weights = [load_policy_module(tmp_path / d / "light_swimmer-sail-s0" / "checkpoints" / "latest.pt").state_dict()
               for d in ("extended", "fresh")]
    for name, value in weights[0].items():
        torch.testing.assert_close(value, weights[1][name], msg=name)
    with pytest.raises(XmorphError, match=r"other settings: ppo\.target_kl \(folder: None, asked: 0\.02\)"):
        run_cell(_tiny_sail_cell(demos, 2, ppo={"target_kl": 0.02}), tmp_path / "extended")
    with pytest.raises(XmorphError, match="other settings: sigma"):
        run_cell(_tiny_sail_cell(demos, 2, sigma=0.5), tmp_path / "extended")
    with pytest.raises(XmorphError, match="trained for 2 iterations, more than the 1"):
        run_cell(_tiny_sail_cell(demos, 1), tmp_path / "extended")
    assert run_cell(_tiny_sail_cell(demos, 2), tmp_path / "extended") == extended  # as asked: the result


def test_a_cell_that_anneals_its_learning_rate_is_not_extended(tmp_path, random_flat_dataset):
    """A linear schedule runs its learning rate down over the budget: a larger budget is another run."""
    from xmorph.errors import XmorphError
    from xmorph.suite import run_cell

    demos = random_flat_dataset("swimmer", steps=20)
    run_cell(_tiny_sail_cell(demos, 1, ppo={"lr_schedule": "linear"}), tmp_path)
    with pytest.raises(XmorphError, match="anneals its learning rate over 1 iterations"):
        run_cell(_tiny_sail_cell(demos, 2, ppo={"lr_schedule": "linear"}), tmp_path)


def test_a_ppo_field_an_older_folder_lacks_is_taken_at_its_default(tmp_path, random_flat_dataset):
    """A cell folder from before `ppo.average_decay` existed ran without averaging: asked for again as it was, its
    result stands; asked for with averaging, it is another run (and its checkpoints hold no average to resume)."""
    from xmorph.errors import XmorphError
    from xmorph.suite import run_cell

    demos = random_flat_dataset("swimmer", steps=20)
    done = run_cell(_tiny_sail_cell(demos, 1), tmp_path)
    config = tmp_path / "light_swimmer-sail-s0" / "config.yaml"
    saved = yaml.safe_load(config.read_text())
    del saved["ppo"]["average_decay"]  # as an older xmorph wrote it
    config.write_text(yaml.safe_dump(saved, sort_keys=False))
    assert run_cell(_tiny_sail_cell(demos, 1), tmp_path) == done
    with pytest.raises(XmorphError, match="other settings: ppo.average_decay"):
        run_cell(_tiny_sail_cell(demos, 2, ppo={"average_decay": 0.9}), tmp_path)


def test_suite_overrides_reach_the_methods_that_have_them_and_a_typo_is_refused(tmp_path, random_flat_dataset):
    """A suite's PPO settings do not concern BC (its cells do not get them) and its finished cell is kept; a
    field no method has (a typo) is an error with a did-you-mean, not silently ignored."""
    from xmorph.config import ConfigError
    from xmorph.errors import XmorphError
    from xmorph.suite import Cell, experiment_cells, experiment_groups, load_experiment, run_cell

    demos = {("swimmer", 20): str(random_flat_dataset("swimmer", steps=20))}
    mismatch = load_experiment("mismatch")
    asked = {"imitators": ["light_swimmer"], "methods": ["bc", "sail"], "steps": 128, "steps_per_iteration": 64}
    bc, sail = experiment_cells(experiment_groups(mismatch, {**asked, "set": {"ppo.target_kl": 0.02,
                                                                              "kl_coef": 0.5}}), demos)
    assert "ppo" not in bc.config and "kl_coef" not in bc.config and "iterations" not in bc.config
    assert sail.config["ppo"] == {"target_kl": 0.02} and sail.config["kl_coef"] == 0.5
    with pytest.raises(ConfigError, match="kl_coeff.*did you mean 'kl_coef'"):
        experiment_cells(experiment_groups(mismatch, {**asked, "set": {"kl_coeff": 0.1}}), demos)
    config = {**bc.config, "updates": 5, "hidden": [16], "eval_episodes": 1}
    first = run_cell(Cell("bc", "bc", config, eval_episodes=1), tmp_path)
    assert run_cell(Cell("bc", "bc", config, eval_episodes=1), tmp_path) == first
    with pytest.raises(XmorphError, match=r"other settings: updates \(folder: 5, asked: 6\)"):
        run_cell(Cell("bc", "bc", {**config, "updates": 6}, eval_episodes=1), tmp_path)


def test_a_suite_refuses_a_changed_cell_before_it_runs_any(tmp_path, random_flat_dataset):
    from xmorph.errors import XmorphError
    from xmorph.suite import Cell, run_cells

    demos = random_flat_dataset("swimmer", steps=20)
    config = {"expert": "swimmer", "imitator": "light_swimmer", "maze": None, "demos": str(demos), "seed": 0,
              "updates": 5, "hidden": [16]}
    run_cells([Cell("bc", "bc", config, eval_episodes=1)], tmp_path, num_cpus=1)
    with pytest.raises(XmorphError, match="cell bc .* other settings: seed"):
        run_cells([Cell("bc", "bc", {**config, "seed": 1}, eval_episodes=1),
                   Cell("other", "bc", config, eval_episodes=1)], tmp_path, num_cpus=1)
    assert not (tmp_path / "other").exists()


def test_a_default_changed_since_a_cell_ran_is_refused_too(tmp_path, random_flat_dataset):
    """The cell does not set explore_steps, but the folder's run resolved it to another value than today's
    default would: an old result of other settings, refused."""
    import yaml

    from xmorph.errors import XmorphError
    from xmorph.suite import run_cell

    demos = random_flat_dataset("swimmer", steps=20)
    cell = _tiny_sail_cell(demos, 1)
    del cell.config["explore_steps"]
    cell.config["pretrain_rounds"] = 0
    run_cell(cell, tmp_path)
    path = tmp_path / cell.name / "config.yaml"
    saved = yaml.safe_load(path.read_text())
    assert saved["explore_steps"] == 50_000
    path.write_text(yaml.safe_dump({**saved, "explore_steps": 20_000}, sort_keys=False))  # as an older default
    with pytest.raises(XmorphError, match=r"explore_steps \(folder: 20000, asked: 50000\)"):
        run_cell(cell, tmp_path)


@pytest.mark.parametrize("method", ["airl", "bc_gail"])
def test_a_finished_adversarial_cell_asked_for_again_is_its_result(method, tmp_path, random_flat_dataset):
    """The method and BC init a GAIL/AIRL cell gets from its name are part of what its folder is checked against."""
    from xmorph.errors import XmorphError
    from xmorph.suite import Cell, run_cell

    config = {"expert": "swimmer", "imitator": "light_swimmer", "maze": None,
              "demos": str(random_flat_dataset("swimmer", steps=20)), "seed": 0, "iterations": 1,
              "steps_per_iteration": 64, "hidden": [16], "disc_hidden": [16], "bc_updates": 5, "eval_every": 100,
              "eval_episodes": 1, "value_warmup": 0}
    first = run_cell(Cell("cell", method, config, eval_episodes=1), tmp_path)
    assert run_cell(Cell("cell", method, config, eval_episodes=1), tmp_path) == first
    with pytest.raises(XmorphError, match="other settings: method"):
        run_cell(Cell("cell", "gail", config, eval_episodes=1), tmp_path)
    # extended by one iteration, it ends where a two-iteration run ends
    extended = run_cell(Cell("cell", method, {**config, "iterations": 2}, eval_episodes=1), tmp_path)
    fresh = run_cell(Cell("cell", method, {**config, "iterations": 2}, eval_episodes=1), tmp_path / "fresh")
    assert extended["evaluation"] == fresh["evaluation"] != first["evaluation"]


def test_average_compare_pairs_the_evaluations_of_one_run_and_checks_it_repeated():
    from benchmarks.probes.average_compare import compare

    last = {"learning_curves": {"a-sail-s0": [[0, 5.0], [10, 1.0], [20, 3.0]]}}
    averaged = {"learning_curves": {"a-sail-s0": [[0, 5.0], [10, 2.0], [20, 2.5]]},
                "last_policy_returns": {"a-sail-s0": 3.0}}
    cell = compare(last, averaged)["cells"]["a-sail-s0"]
    assert cell["same_init"] and cell["same_last_policy"] and cell["evaluations"] == 2
    assert cell["averaged_above"] == 1 and (cell["last_final"], cell["averaged_final"]) == (3.0, 2.5)
    assert cell["last_mean"] == 2.0 and cell["averaged_mean"] == 2.25
    averaged["last_policy_returns"]["a-sail-s0"] = 4.0  # the averaged run's own last policy ended elsewhere
    assert not compare(last, averaged)["summary"]["all_runs_repeated"]


def test_suite_progress_counts_cells_with_an_eta():
    from xmorph.suite import _progress

    assert _progress(3, 12, 250.0) == "[3/12 cells, 0:04:10 elapsed, ETA 0:12:30]"
    assert _progress(12, 12, 3725.0) == "[12/12 cells, 1:02:05 elapsed]"
    assert _progress(0, 12, 30.0) == "[0/12 cells, 0:00:30 elapsed]"  # no ETA before a cell has ended


def test_the_suite_says_where_its_running_cells_stand(tmp_path):
    from xmorph.suite import Cell, running_status

    def run(name: str, iterations: int, steps: list[int]) -> None:
        folder = tmp_path / name
        folder.mkdir()
        (folder / "config.yaml").write_text(yaml.safe_dump({"iterations": iterations}))
        (folder / "metrics.jsonl").write_text("".join(json.dumps({"step": k}) + "\n" for k in steps))

    cells = [Cell(name=f"heavy_ant-umaze-sail-s{k}", method="sail", config={"imitator": "heavy_ant", "seed": k})
             for k in range(3)]
    assert running_status(cells, tmp_path) == ""  # all queued
    run(cells[0].name, 100, [0, 1, 2, 40])
    run(cells[1].name, 100, [])  # started: its controller is adapted first
    run("controller-heavy_ant-s1", 244, [1, 2, 88])
    assert running_status(cells, tmp_path) == ("running: heavy_ant-umaze-sail-s0 iteration 40/100; "
                                               "heavy_ant-umaze-sail-s1 controller-heavy_ant-s1 iteration 88/244")
    run(cells[2].name, 100, [])
    assert running_status(cells[2:], tmp_path) == "running: heavy_ant-umaze-sail-s2 pre-training"


def test_an_experiment_runs_on_a_ray_cluster_of_a_head_and_a_worker(tmp_path):
    """A Ray head (no CPUs of its own) and one worker node, started as separate processes with `ray start` as on
    a cluster, sharing an authentication token; a two-cell grid driven through --address by a third process
    runs its cells on the worker and writes their results to the shared run folder."""
    import contextlib
    import os
    import secrets
    import shutil
    import signal
    import socket
    import subprocess
    import sys
    import time

    token = tmp_path / "ray_token"  # Ray's token authentication: every node and the driver read the same token
    token.write_text(secrets.token_hex(32))

    ray = shutil.which("ray") or os.path.join(os.path.dirname(os.sys.executable), "ray")
    with socket.socket() as s:  # a free port for the head
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"127.0.0.1:{port}"
    common = ["--disable-usage-stats", "--include-dashboard=false"]
    env = {**os.environ, "RAY_worker_niceness": "0", "RAY_AUTH_TOKEN_PATH": str(token)}
    # `ray start --block` keeps each node's processes in the foreground, so that stopping them here touches no
    # other Ray instance on the machine (`ray stop` would stop every one). A shell's background job ignores
    # SIGINT, and its children inherit that: each node gets SIGINT back, or it would not stop on it.
    nodes = []

    def sigint_back():
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    try:
        nodes.append(subprocess.Popen([ray, "start", "--head", f"--port={port}", "--num-cpus=0", "--block",
                                       "--node-ip-address=127.0.0.1", *common], env=env, start_new_session=True,
                                      preexec_fn=sigint_back, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # the head's GCS is listening
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert nodes[0].poll() is None, "the Ray head exited"
            time.sleep(0.5)
        nodes.append(subprocess.Popen([ray, "start", f"--address={address}", "--num-cpus=1", "--block",
                                       "--node-ip-address=127.0.0.1", "--disable-usage-stats"], env=env,
                                      start_new_session=True, preexec_fn=sigint_back, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        sweep = tmp_path / "lr.yaml"
        sweep.write_text(yaml.safe_dump({"methods": ["bc"], "expert": "point", "imitators": ["point"],
                                         "num_demos": 2, "set": {"updates": 20, "hidden": [16]},
                                         "grid": {"lr": [1e-3, 3e-4]}, "eval_episodes": 1}))
        # the driver in a process of its own, as on a cluster (this one has met local Ray instances' tokens)
        done = subprocess.run([sys.executable, "-m", "xmorph.cli", "suite", str(sweep), "--out",
                               str(tmp_path / "out"), "--address", address], capture_output=True, text=True,
                              env=env, timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        out = done.stdout
        results = json.loads((tmp_path / "out" / "lr.json").read_text())["cells"]
        assert sorted(r["name"] for r in results) == ["point-bc-lr=0.0003-s0", "point-bc-lr=0.001-s0"]
        assert "[2/2 cells" in out and "| point | - | bc (lr=0.001) |" in out
        for r in results:
            assert (tmp_path / "out" / "cells" / r["name"] / "result.json").is_file()
    finally:
        for node in reversed(nodes):  # SIGINT: `ray start --block` stops the processes it started
            node.send_signal(signal.SIGINT)
        for node in reversed(nodes):
            try:
                node.wait(timeout=60)
            except subprocess.TimeoutExpired:
                pass
            with contextlib.suppress(ProcessLookupError):  # whatever is left of the node
                os.killpg(node.pid, signal.SIGKILL)

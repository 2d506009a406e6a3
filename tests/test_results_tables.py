"""Every results table in the README and the docs is what `python -m benchmarks.tables` makes from the committed
run summaries: a table edited by hand, or a summary changed without regenerating, fails here."""

from __future__ import annotations

import pytest

from benchmarks import tables


def test_every_committed_table_and_embedded_copy_is_what_the_generator_makes():
    files = tables.render()
    assert {p.name for p in files if p.parent == tables.OUT} >= {"antmaze.md", "mismatch.md", "headline.md"}
    stale = [str(p.relative_to(tables.ROOT)) for p, text in files.items()
             if not p.is_file() or p.read_text() != text]
    assert stale == [], f"run `python -m benchmarks.tables`: {stale}"
    readme = (tables.ROOT / "README.md").read_text()
    assert "<!-- table: headline -->\n| experiment | result | details |" in readme


def test_the_generator_rewrites_a_stale_embedded_table(tmp_path, monkeypatch):
    page = tmp_path / "page.md"
    page.write_text("before\n<!-- table: threads -->\n| an old table |\n<!-- /table -->\nafter\n")
    monkeypatch.setattr(tables, "PAGES", [page])
    new = tables.render()[page]
    assert new.startswith("before\n<!-- table: threads -->\n| seconds per iteration") and new.endswith(
        "<!-- /table -->\nafter\n") and "| an old table |" not in new
    page.write_text("<!-- table: nope -->\n<!-- /table -->\n")
    with pytest.raises(SystemExit, match="no table named 'nope'"):
        tables.render()


def test_the_ablation_tables_and_figure_come_from_the_suite_summary(tmp_path, monkeypatch):
    """Table 3's rows (a beta per row, the MLP last; a column per task and part) and Figure 4a's curves (in env
    steps) from the suite summaries, a later summary's cell replacing an earlier one's of the same name."""
    import json

    def cell(variant, seed, final, config, init=None, iterations=2):
        c = {"name": f"{variant}-s{seed}", "variant": variant,
             "config": {"seed": seed, "beta": 0.05, "steps_per_iteration": 2048, "iterations": iterations,
                        "value_warmup": 1, **config},
             "evaluation": {"mean_return": final}, "env_steps": 4096,
             "learning_curve": [[0, final / 2], [2, final]]}
        return {**c, "init_evaluation": {"mean_return": init}} if init is not None else c

    def summary(name, cells):
        (tmp_path / f"{name}.json").write_text(json.dumps({"cells": cells, "command": "xmorph suite x",
                                                           "commit": "abc1234f", "machine": {"cpu_model": "cpu"}}))

    summary("inits", [cell("table3-beta=0.2", 0, 5.0, {"beta": 0.2}, init=5.0, iterations=1),
                      cell("table3_heavy_ant-beta=0.1", 0, 8.0, {"beta": 0.1}, init=8.0, iterations=1)])
    summary("abl", [cell("table3-beta=0.2", 0, 10.0, {"beta": 0.2}, init=5.0), cell("sail", 0, 30.0, {}, init=20.0),
                    cell("sail", 1, 50.0, {}, init=40.0), cell("table3_mlp", 0, 7.0, {"predictor": "mlp"}, init=3.0),
                    cell("no_kl", 0, 1.0, {})])
    monkeypatch.setattr(tables, "RESULTS", tmp_path)
    monkeypatch.setattr(tables, "ABLATION_SOURCES", ["inits", "abl"])
    markdown, data = tables.state_predictor_beta()
    assert data["columns"] == ["HalfCheetah-20 init", "HalfCheetah-20 final", "HeavyAnt init"]
    assert "| 0.05 | 30.0 +- 10.0 (2) [2215.7] | 40.0 +- 10.0 (2) | - |" in markdown
    assert "| 0.2 | 5.0 +- 0.0 (1) [1289.2] | 10.0 +- 0.0 (1) | - |" in markdown  # the trained cell replaced it
    assert "| 0.1 | - | - | 8.0 +- 0.0 (1) [1219.3] |" in markdown
    assert markdown.index("| 0.05 |") < markdown.index("| MLP (none) | 3.0 +- 0.0 (1) [1123.8] | 7.0")
    markdown, data = tables.ablation_curves()
    assert [c["variant"] for c in data["curves"]] == ["sail", "no_kl"]
    assert data["curves"][0]["curves"][1] == [[0, 25.0], [4096, 50.0]]
    tables.plot_ablation_curves(data, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000


def test_the_paper_claims_are_checked_against_the_tables(monkeypatch):
    rows = [{"task": "hopper", "num_demos": 10, "method": m, "mean_return": v}
            for m, v in (("sail", 50.0), ("bc", 60.0), ("sail_init", 40.0))]
    monkeypatch.setattr(tables, "standard", lambda: ("", {"rows": rows}))
    monkeypatch.setattr(tables, "vae_bc", lambda: ("", {"rows": [
        {"task": "hopper", "vae_beta": None, "mean_return": 10.0},
        {"task": "hopper", "vae_beta": 0.1, "mean_return": 11.0}]}))
    monkeypatch.setattr(tables, "state_predictor_beta", lambda: ("", {"rows": [
        {"column": "HeavyAnt init", "beta": b, "mean_return": v} for b, v in ((0.1, 9.0), (0.2, 3.0), (None, 5.0))]}))
    monkeypatch.setattr(tables, "ablation_curves", lambda: ("", {"curves": [
        {"variant": "sail", "final_per_seed": [5.0, 7.0]}, {"variant": "no_kl", "final_per_seed": [4.0]}]}))
    _, data = tables.paper_claims()
    assert [(c["claim"], c["holds"]) for c in data["claims"]] == [
        ("hopper-10: SAIL final above BC", False), ("hopper-10: SAIL final at or above its init", True),
        ("hopper-50: VAE-BC (beta 0.1) below BC", False),
        ("Table 3, HeavyAnt init: the best beta-VAE (beta 0.1) above the plain MLP", True),
        ("half_cheetah-20: SAIL without the KL term below SAIL", True)]

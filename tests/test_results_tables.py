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

"""MkDocs hooks.

- The command-line reference is generated from xmorph's own argparse parser at build time, so it cannot drift
  from the code: a page that holds the line ``<!-- xmorph-cli -->`` gets every command's --help.
- A page may link a file of the repository outside docs/ (a result file, a plot) by its path relative to the
  page, as it reads on a repository browser; the site gets a copy under ``_repo/`` and the link points there.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from mkdocs.structure.files import File

MARKER = "<!-- xmorph-cli -->"
LINK = re.compile(r"(\]\()([^)\s#]+)((?:#[^)\s]*)?\))")
COPIES = "_repo"


def _commands(parser: argparse.ArgumentParser, prefix: str) -> list[tuple[str, argparse.ArgumentParser]]:
    found = [(prefix, parser)]
    for action in parser._actions:  # argparse keeps its subcommands here, and nowhere public
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found += _commands(sub, f"{prefix} {name}")
    return found


def _outside(docs: Path, page_src: str, target: str) -> Path | None:
    """The repository file that `target`, linked from the page, names when it lies outside docs/."""
    if "://" in target or target.startswith(("/", "mailto:")):
        return None
    path = (docs / page_src).parent.joinpath(target).resolve()
    repo = docs.parent.resolve()
    if path.is_relative_to(docs.resolve()) or not path.is_relative_to(repo) or not path.is_file():
        return None
    return path.relative_to(repo)


def on_files(files, config):
    docs = Path(config["docs_dir"])
    seen = set()
    for page in [f for f in files if f.src_uri.endswith(".md")]:
        for _, target, _ in LINK.findall(Path(page.abs_src_path).read_text()):
            outside = _outside(docs, page.src_uri, target)
            if outside is not None and outside not in seen:
                seen.add(outside)
                files.append(File.generated(config, f"{COPIES}/{outside.as_posix()}",
                                            abs_src_path=str(docs.parent / outside)))
    return files


def on_page_markdown(markdown: str, page, config, files) -> str:
    docs = Path(config["docs_dir"])

    def relink(match: re.Match) -> str:
        outside = _outside(docs, page.file.src_uri, match.group(2))
        if outside is None:
            return match.group(0)
        depth = len(Path(page.file.src_uri).parent.parts)
        return f"{match.group(1)}{'../' * depth}{COPIES}/{outside.as_posix()}{match.group(3)}"

    markdown = LINK.sub(relink, markdown)
    if MARKER in markdown:
        from xmorph.cli import build_parser

        sections = []
        for name, parser in _commands(build_parser(), "xmorph"):
            parser.prog = name
            sections.append(f"## `{name}`\n\n```text\n{parser.format_help().rstrip()}\n```\n")
        markdown = markdown.replace(MARKER, "\n".join(sections))
    return markdown

"""mkdocs hooks (mkdocs.yml): the site's front page is README.md, and the command-line page is generated from
``experiments.cli``'s parser, so neither can drift from its source."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI_MARKER = "<!-- cli-reference -->"


def readme_for_site(text: str) -> str:
    """README's links point into ``docs/`` from the repository root; the site's pages live in ``docs/``."""
    return re.sub(r"\]\(docs/", "](", text)


def cli_reference() -> str:
    """Every sub-command's ``--help``, as the parser prints it (80 columns)."""
    import argparse

    from experiments.cli import build_parser

    os.environ["COLUMNS"] = "100"
    parser = build_parser()
    blocks = [("odor-marl", parser)]
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    for name, sub in subs[0].choices.items():
        blocks.append((f"odor-marl {name}", sub))
        nested = [a for a in sub._actions if isinstance(a, argparse._SubParsersAction)]
        for inner, study in (nested[0].choices.items() if nested else ()):
            blocks.append((f"odor-marl {name} {inner}", study))
    return "\n".join(f"## `{title}`\n\n```text\n{p.format_help().rstrip()}\n```\n" for title, p in blocks)


def on_page_markdown(markdown: str, page, config, files) -> str:
    if page.file.src_uri == "index.md":
        return readme_for_site((ROOT / "README.md").read_text())
    if CLI_MARKER in markdown:
        return markdown.replace(CLI_MARKER, cli_reference())
    return markdown

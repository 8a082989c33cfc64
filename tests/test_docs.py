"""Every code block of README.md and docs/ works: Python blocks run (each page's blocks in turn, in one fresh
namespace, in a scratch folder; a page that imports RLlib, BenchMARL or AgileRL in that stack's venv), shell
commands are checked (an ``odor-marl`` command must parse with the command line's own parser and name existing
presets, a script must exist and answer ``--help``, an extra must be declared), and the site builds with no
warning. The preset pages must say what the presets say now."""

from __future__ import annotations

import importlib.metadata
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration  # the site and every command of README and docs/

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.M | re.S)
#: Python blocks that import one of these run in that stack's own venv (made by its smoke script, which the test
#: command runs before pytest); without the venv they are skipped.
STACK_VENVS = {"ray": ".venv-rllib", "benchmarl": ".venv-benchmarl", "agilerl": ".venv-agilerl"}
#: Shell commands that are not this project's (what they do is their tools' business).
FOREIGN = {"ray", "mkdocs", "git", "cd", "source"}


def blocks(page: Path, language: str) -> list[str]:
    return [code for lang, code in FENCE.findall(page.read_text()) if lang == language]


def _name(page: Path) -> str:
    return str(page.relative_to(ROOT))


PYTHON_PAGES = [p for p in PAGES if blocks(p, "python")]
SHELL_PAGES = [p for p in PAGES if blocks(p, "bash")]


def test_the_pages_have_code_to_check():
    assert ROOT / "README.md" in PYTHON_PAGES and len(PYTHON_PAGES) >= 15 and len(SHELL_PAGES) >= 5


@pytest.mark.parametrize("page", PYTHON_PAGES, ids=_name)
def test_python_blocks_run(page, tmp_path, monkeypatch):
    code = "\n\n".join(blocks(page, "python"))
    imported = set(re.findall(r"^\s*(?:from|import) (\w+)", code, re.M))
    stacks = [venv for module, venv in STACK_VENVS.items() if module in imported]
    if not stacks:  # the main venv's libraries: run here, in a fresh namespace in a scratch folder
        monkeypatch.chdir(tmp_path)
        exec(compile(code, str(page), "exec"), {"__name__": "__main__"})
        return
    python = ROOT / stacks[0] / "bin" / "python"
    if not python.is_file():
        pytest.skip(f"{_name(page)} needs {stacks[0]} (made by its smoke script, scripts/test_*.sh)")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    done = subprocess.run([python, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{_name(page)}:\n{done.stderr[-3000:]}"


def commands(page: Path) -> list[list[str]]:
    """Each shell command of the page's bash blocks as words: comments dropped, continuations joined, leading
    ``VAR=value`` assignments removed."""
    out = []
    for code in blocks(page, "bash"):
        for line in code.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            while words and re.match(r"^[A-Z_]+=", words[0]):
                words = words[1:]
            if words:
                out.append(words)
    return out


def _check_odor_marl(argv: list[str]) -> None:
    from experiments.cli import build_parser
    from odor_marl.world.config import PRESETS

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exit_:
        raise AssertionError(f"odor-marl {shlex.join(argv)} does not parse") from exit_
    config = getattr(args, "config", None)
    assert config is None or config in PRESETS or Path(ROOT, config).is_file(), f"no preset or file {config!r}"


def _check_script(words: list[str]) -> None:
    if words[:2] == ["python", "-m"]:
        target = [sys.executable, "-m", words[2]]
        assert (ROOT / (words[2].replace(".", "/") + ".py")).is_file(), f"no module {words[2]}"
    else:
        path = next(w for w in words[1:] if w.endswith(".py"))
        assert (ROOT / path).is_file(), f"no script {path}"
        target = [sys.executable, str(ROOT / path)]
    done = subprocess.run([*target, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MPLBACKEND": "Agg"})  # fmt: skip
    assert done.returncode == 0, f"{shlex.join(words)}: --help failed:\n{done.stderr[-2000:]}"


def _check_pip(words: list[str]) -> None:
    extras = importlib.metadata.metadata("odor-marl").get_all("Provides-Extra")
    for word in words[2:]:
        for group in re.findall(r"\[([\w,-]+)\]", word):
            unknown = set(group.split(",")) - set(extras)
            assert not unknown, f"pip {shlex.join(words[1:])}: no extra {sorted(unknown)}"


@pytest.mark.parametrize("page", SHELL_PAGES, ids=_name)
def test_shell_commands_are_current(page):
    for words in commands(page):
        tool = words[0]
        if tool == "odor-marl":
            _check_odor_marl(words[1:])
        elif tool == "bash":
            assert (ROOT / words[1]).is_file(), f"no script {words[1]}"
        elif tool == "python" or tool.endswith("/python"):
            _check_script(words)
        elif tool == "pip":
            _check_pip(words)
        else:
            assert tool in FOREIGN, f"{_name(page)}: no check for this kind of command: {shlex.join(words)}"


def test_the_preset_pages_are_current():
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "docs_presets.py"), "--check"], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr


def test_the_leaderboard_is_current():
    """docs/leaderboard.md is what scripts/leaderboard.py writes from the shipped reference and the committed results
    (each of which must pass the result format's check)."""
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "leaderboard.py"), "--check"], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr


def test_the_site_builds_without_warnings(tmp_path):
    """``mkdocs build --strict``: a broken link, a page missing from the nav or a docstring griffe cannot read fails."""
    pytest.importorskip("mkdocs")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    front = (tmp_path / "site" / "index.html").read_text()
    assert "The env in ten lines" in front  # the front page is README
    assert "odor-marl study memory" in (tmp_path / "site" / "cli" / "index.html").read_text()

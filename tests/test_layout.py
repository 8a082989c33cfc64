"""The layout's rules beside the import contracts (``lint-imports``): no two modules import each other, type-only
imports included, and no module of the packages runs over 400 lines."""

from __future__ import annotations

from pathlib import Path

import pytest

grimp = pytest.importorskip("grimp")  # import-linter's graph builder (the dev extra)

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("odor_marl", "baselines", "mcofis", "experiments")


def test_no_two_modules_import_each_other():
    graph = grimp.build_graph(*PACKAGES, exclude_type_checking_imports=False)
    pairs = {tuple(sorted((a, b))) for a in graph.modules for b in graph.find_modules_directly_imported_by(a)
             if a in graph.find_modules_directly_imported_by(b)}  # fmt: skip
    assert not pairs, sorted(pairs)


def test_no_module_runs_over_400_lines():
    long = {str(p.relative_to(ROOT)): n for package in PACKAGES for p in (ROOT / package).rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 400}  # fmt: skip
    assert not long, long

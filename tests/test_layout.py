"""The test tree collects in any subset: test and helper modules have unique names, none imports ``conftest``."""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

TESTS = Path(__file__).parent


def _top_level_modules() -> list[Path]:
    """Test and helper modules pytest imports by their bare name (folders without ``__init__.py``)."""
    return [p for p in TESTS.rglob("*.py") if p.name != "conftest.py" and not (p.parent / "__init__.py").exists()]


def test_module_names_are_unique() -> None:
    """No two test or helper modules outside packages share a file name (pytest could import only one)."""
    counts = Counter(p.name for p in _top_level_modules())
    assert [name for name, n in counts.items() if n > 1] == []


def test_no_test_imports_conftest() -> None:
    """Helpers live in uniquely named modules (``game_helpers.py``): ``conftest`` names a different file per folder."""
    bad = []
    for path in TESTS.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            bad += [str(path.relative_to(TESTS)) for n in names if n and n.split(".")[0] == "conftest"]
    assert bad == []

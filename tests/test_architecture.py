"""The floors of the package (docs/architecture.md): imports run only downward, without cycles."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import harvestplan

PACKAGE = Path(harvestplan.__file__).parent
DOC = Path(__file__).parents[1] / "docs" / "architecture.md"

# floor of each top-level part of the package (docs/architecture.md); a module may import its own
# part and lower floors, never a higher one or a sibling on its own floor. Floor 0 is split in
# two: errors and the release number below the rest of the foundation, which may use them.
FLOORS = {
    "errors": 0, "_version": 0,
    "util": 0.5, "seeds": 0.5, "schemas": 0.5, "envs": 0.5,
    "robot": 1,
    "scene": 2,
    "sim": 3,
    "planners": 4, "game": 4, "plotting": 4, "export": 4,
    "learning": 5, "online": 5, "rows": 5,
    "experiments": 6, "service": 6, "solver": 6,
    "": 7, "cli": 8,  # "" is harvestplan/__init__.py, the flat public API
}
PACKED_COLUMN = re.compile(r"^(AF|GF|GI|FI|MI|RP|OUT)_[A-Z0-9_]+$")


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """Package modules imported anywhere in the file (function-level and TYPE_CHECKING imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("harvestplan"):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in modules else node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name == "harvestplan" or a.name.startswith("harvestplan."))
    return {m for m in found if m in modules}


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(path, modules) - {name} for name, path in modules.items()}


def test_every_part_has_a_floor() -> None:
    """Each top-level module or sub-package is placed on a floor."""
    assert {_part(m) for m in _modules()} <= set(FLOORS)


def test_no_import_runs_up_or_sideways() -> None:
    """A module imports only its own part or parts on lower floors."""
    bad = {(a, b) for a, targets in _graph().items() for b in targets
           if _part(a) != _part(b) and FLOORS[_part(b)] >= FLOORS[_part(a)]}
    assert bad == set()


def test_no_import_cycles() -> None:
    """The module import graph has no cycle (Tarjan's strongly connected components)."""
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = [stack.pop()]
            while comp[-1] != v:
                comp.append(stack.pop())
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert cycles == []


def test_packed_columns_stay_in_sim() -> None:
    """No file outside sim/ names a packed kernel column (AF_*, GF_*, FI_*, OUT_* ...)."""
    bad = []
    for name, path in _modules().items():
        if _part(name) == "sim":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "socket":
                continue  # the standard library's socket.AF_INET is not a kernel column
            ident = node.attr if isinstance(node, ast.Attribute) else node.id if isinstance(node, ast.Name) else None
            if ident is not None and PACKED_COLUMN.match(ident):
                bad.append((name, ident))
    assert bad == []


def test_docs_show_the_same_floors() -> None:
    """docs/architecture.md's table puts every part on the floor this test enforces (0.5 is floor 0's upper half)."""
    documented = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        row = re.match(r"^\| (\d+) \| ([^|]+) \|", line)
        if row:
            for part in re.findall(r"`([^`]+)`", row.group(2)):
                documented["" if part == "harvestplan/__init__.py" else part] = int(row.group(1))
    assert documented == {part: int(floor) for part, floor in FLOORS.items()}


def test_test_modules_have_unique_basenames() -> None:
    """No two test files outside a package share a basename (pytest's default import mode stops on a clash)."""
    tests = Path(__file__).parent
    seen: dict[str, Path] = {}
    clashes = []
    for path in sorted(tests.rglob("test_*.py")):
        if (path.parent / "__init__.py").exists():
            continue
        if path.name in seen:
            clashes.append(f"{seen[path.name].relative_to(tests)} and {path.relative_to(tests)}")
        seen.setdefault(path.name, path)
    assert not clashes, f"rename one of each pair: {clashes}"

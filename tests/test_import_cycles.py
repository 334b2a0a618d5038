"""No import loops among cpt's modules (static: every import statement of each module, read with ast).

A loop works only while its modules happen to be imported in one order, and it hides which module is
the lower one; the fix is to move what both sides share into a module below them. An import inside a
function counts too: it only defers the loop to the first call. ``if TYPE_CHECKING:`` imports never
run and do not count. A package importing a module above it is tests/test_packages.py's job.
"""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def _modules(src: Path = SRC) -> dict[str, Path]:
    """Dotted name -> file of every module of every package's Python package (src/<pkg>/<pkg>/...)."""
    out = {}
    for pkg_dir in sorted(p for p in src.glob("*/*") if p.is_dir() and p.name == p.parent.name):
        for path in sorted(pkg_dir.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = path.relative_to(pkg_dir.parent).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _run_imports(tree: ast.Module):
    """Every import statement that can run: at module level and in functions and classes, not under
    ``if TYPE_CHECKING:``."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and (getattr(node.test, "id", None) == "TYPE_CHECKING"
                                         or getattr(node.test, "attr", None) == "TYPE_CHECKING"):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in skip]


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The cpt modules ``name`` imports. ``from p import m`` with m a module is an edge to m alone; to p
    itself only for a name p's ``__init__`` defines."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in _run_imports(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
            continue
        base = node.module or ""
        if node.level:
            up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
            base = ".".join([*up, *([node.module] if node.module else [])])
        for alias in node.names:
            sub = f"{base}.{alias.name}"
            out.add(sub if sub in modules else base)
    return {m for m in out if m in modules and m != name}


def _graph(src: Path = SRC) -> dict[str, set[str]]:
    modules = _modules(src)
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    try:
        graphlib.TopologicalSorter(graph).prepare()
    except graphlib.CycleError as exc:
        return exc.args[1][::-1]  # importer first
    return None


def test_modules_are_found():
    """Guards against a glob that finds nothing (and so no cycle)."""
    graph = _graph()
    assert "cpt_ros.node" in graph and "cpt_mission.layers" in graph, sorted(graph)[:20]
    assert "cpt_mission.params" in graph["cpt_mission.layers"]


def test_no_import_cycles():
    graph = _graph()
    cycle = _cycle(graph)
    assert cycle is None, "import loop: " + " -> ".join(cycle)


def test_finder_sees_a_loop_and_its_forms(tmp_path):
    """A loop through ``from . import``, a package ``__init__``, a try block and a function-level import
    is found; a TYPE_CHECKING import is not an edge."""
    pkg = tmp_path / "cpt_x" / "cpt_x"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .a import A\n")
    (pkg / "a.py").write_text("try:\n    from . import b\nexcept ImportError:\n    pass\nA = 1\n")
    (pkg / "b.py").write_text("import cpt_x\n")
    (pkg / "b.py").write_text("def f():\n    import cpt_x\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from cpt_x import d\n")
    (pkg / "d.py").write_text("from cpt_x import c\n")
    graph = _graph(tmp_path)
    assert graph["cpt_x.a"] == {"cpt_x.b"} and graph["cpt_x.b"] == {"cpt_x"} and graph["cpt_x.c"] == set()
    cycle = _cycle(graph)
    assert cycle and set(cycle) == {"cpt_x", "cpt_x.a", "cpt_x.b"}
    (pkg / "b.py").write_text("")
    assert _cycle(_graph(tmp_path)) is None

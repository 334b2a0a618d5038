"""The workspace as ROS 2 packages: package.xml dependencies, declared imports, a colcon build.

Every check iterates ``src/*/package.xml``, so a package added to src/ is covered without editing
this file. colcon orders a build by these declarations and a ROS install resolves run-time
dependencies from them, so an import that is not declared, or a cycle, breaks the workspace on a
real ROS 2 install even while the editable venv install hides it.
"""

from __future__ import annotations

import ast
import graphlib
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
# Conditions a package.xml may test (REP 149), as on a ROS 2 Jazzy install with Python 3.
CONDITIONS = {"ROS_VERSION": "2", "ROS_DISTRO": "jazzy", "ROS_PYTHON_VERSION": "3"}
# Dependency kinds that order a colcon build or must be present at run or test time.
DEP_KINDS = ("buildtool_depends", "build_depends", "build_export_depends", "buildtool_export_depends",
             "exec_depends", "test_depends")
# `name = module.path:func` in setup.py console_scripts.
ENTRY_POINT = re.compile(r"^\s*[\w.-]+\s*=\s*([\w.]+)\s*:")
SKIP_DIRS = {"build", "install", "log", "__pycache__", ".pytest_cache"}
# (package, cpt dependency) pairs that are needed without a Python import (e.g. executables or
# share/ files of the dependency used at run time); add a pair with a comment why.
USED_WITHOUT_IMPORT: set[tuple[str, str]] = {
    # the launcher starts these packages' nodes (executables from the layer registry, cpt_viz_node)
    ("cpt_bringup", "cpt_behaviors"), ("cpt_bringup", "cpt_declare"), ("cpt_bringup", "cpt_peers"),
    ("cpt_bringup", "cpt_viz"),
}


@dataclass
class Pkg:
    name: str
    path: Path
    deps: dict[str, set[str]] = field(default_factory=dict)  # kind -> names

    def declared(self, *kinds: str) -> set[str]:
        return set().union(*(self.deps[k] for k in kinds))


def _load_packages() -> dict[str, Pkg]:
    pkgs = {}
    for xml in sorted(SRC.glob("*/package.xml")):
        p = parse_package(str(xml))  # also validates it (as colcon and rosdep do)
        p.evaluate_conditions(CONDITIONS)
        deps = {k: {d.name for d in getattr(p, k) if d.evaluated_condition is not False} for k in DEP_KINDS}
        assert p.name == xml.parent.name, f"{xml}: <name>{p.name}</name> differs from its folder"
        pkgs[p.name] = Pkg(p.name, xml.parent, deps)
    return pkgs


PACKAGES = _load_packages()


@dataclass(frozen=True)
class Use:
    """One reference from a package's Python file to a cpt package (an import or an entry point)."""

    file: Path
    line: int
    module: str  # dotted, e.g. cpt_behaviors.nodes.common

    @property
    def top(self) -> str:
        return self.module.split(".")[0]

    def __str__(self) -> str:
        return f"{self.file.relative_to(ROOT)}:{self.line}: {self.module}"


def _python_files(pkg: Pkg):
    for path in sorted(pkg.path.rglob("*.py")):
        if not SKIP_DIRS.intersection(path.relative_to(pkg.path).parts[:-1]):
            yield path


def _uses(path: Path) -> list[Use]:
    """Absolute imports (also inside functions), literal importlib.import_module() and entry points."""
    uses = []
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            uses += [Use(path, node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            # `from cpt_x import nodes` imports the module cpt_x.nodes
            top_only = "." not in node.module and any(a.name == "nodes" for a in node.names)
            uses.append(Use(path, node.lineno, f"{node.module}.nodes" if top_only else node.module))
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None))
              in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)):
            uses.append(Use(path, node.lineno, node.args[0].value))
        elif path.name == "setup.py" and isinstance(node, ast.Constant) and isinstance(node.value, str):
            m = ENTRY_POINT.match(node.value)
            if m:
                uses.append(Use(path, node.lineno, m.group(1)))
    return sorted({u for u in uses if u.top.startswith("cpt_")}, key=lambda u: (u.line, u.module))


def _is_test_file(pkg: Pkg, path: Path) -> bool:
    return path.relative_to(pkg.path).parts[0] == "test"


def test_every_package_is_found():
    """Guards the generic tests below against a glob that silently finds nothing."""
    assert "cpt_interfaces" in PACKAGES and len(PACKAGES) >= 2, sorted(PACKAGES)


def _graph() -> tuple[dict[str, set[str]], dict[tuple[str, str], list[str]]]:
    """Workspace packages -> the workspace packages they declare (any kind), and the kinds per edge."""
    graph: dict[str, set[str]] = {name: set() for name in PACKAGES}
    kinds: dict[tuple[str, str], list[str]] = {}
    for pkg in PACKAGES.values():
        for kind, names in pkg.deps.items():
            for dep in sorted(names & PACKAGES.keys()):
                graph[pkg.name].add(dep)
                kinds.setdefault((pkg.name, dep), []).append(kind.removesuffix("s"))
    return graph, kinds


def _path(graph: dict[str, set[str]], start: str, goal: str) -> list[str] | None:
    """A dependency chain start -> ... -> goal, or None (breadth first: the shortest)."""
    prev: dict[str, str | None] = {start: None}
    todo = [start]
    while todo:
        cur = todo.pop(0)
        if cur == goal:
            chain = [cur]
            while prev[chain[-1]] is not None:
                chain.append(prev[chain[-1]])
            return chain[::-1]
        for nxt in sorted(graph.get(cur, ())):
            if nxt not in prev:
                prev[nxt] = cur
                todo.append(nxt)
    return None


def test_package_dependencies_have_a_topological_order():
    """colcon refuses a cycle among workspace packages (test deps included: they order the build too)."""
    unknown = [f"{pkg.name} <{kind.removesuffix('s')}>{dep} (no src/{dep}/package.xml)"
               for pkg in PACKAGES.values() for kind, names in pkg.deps.items()
               for dep in sorted(names) if dep.startswith("cpt_") and dep not in PACKAGES]
    assert not unknown, "package.xml names cpt packages that do not exist: " + "; ".join(unknown)
    graph, kinds = _graph()
    cycle = _find_cycle(graph)
    if cycle:
        edges = [f"{a} -({'/'.join(kinds[(a, b)])})-> {b}" for a, b in zip(cycle, cycle[1:], strict=False)]
        pytest.fail("package.xml dependency cycle: " + ", ".join(edges))


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle as [a, b, ..., a] with each node depending on the next, or None if an order exists."""
    try:
        order = list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as exc:
        return exc.args[1][::-1]  # graphlib lists it from dependency to dependent
    assert set(order) >= set(graph)
    return None


def test_cycle_finder_reports_the_cycle():
    """The order check must name a cycle's packages in dependency direction, and accept a DAG."""
    assert _path({"a": {"b"}, "b": {"c"}, "c": set()}, "a", "c") == ["a", "b", "c"]
    assert _path({"a": {"b"}, "b": set(), "c": {"a"}}, "a", "c") is None
    assert _find_cycle({"a": {"b"}, "b": {"c"}, "c": set(), "d": {"a", "c"}}) is None
    cycle = _find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}})
    assert cycle[0] == cycle[-1] and len(cycle) == 4
    assert all(nxt in {"a": {"b"}, "b": {"c"}, "c": {"a"}}[cur] for cur, nxt in zip(cycle, cycle[1:], strict=False))


def test_cpt_imports_are_declared_and_no_foreign_nodes():
    """An import of a cpt package needs a declaration (exec_depend/depend; test_depend for test/);
    another package's nodes/ modules are private to it (shared node code belongs in a library package)."""
    graph, _ = _graph()
    undeclared, foreign_nodes, unknown = [], [], []
    for pkg in PACKAGES.values():
        run_deps = pkg.declared("exec_depends")  # <depend> counts: catkin_pkg expands it into exec too
        for path in _python_files(pkg):
            test_file = _is_test_file(pkg, path)
            for use in _uses(path):
                other = use.top
                if other == pkg.name:
                    continue
                if other not in PACKAGES:
                    unknown.append(f"{use} (no package {other} in src/)")
                    continue
                parts = use.module.split(".")
                if len(parts) > 1 and parts[1] == "nodes":
                    foreign_nodes.append(f"{use} ({pkg.name} imports {other}'s nodes)")
                if other not in run_deps and not (test_file and other in pkg.deps["test_depends"]):
                    need = "<test_depend> (or <exec_depend>)" if test_file else "<exec_depend> or <depend>"
                    back = _path(graph, other, pkg.name)
                    fix = ""
                    if back:
                        fix = f"; declaring it would close the cycle {' -> '.join([pkg.name, *back])}: break that chain first (drop a stale declaration or move code)"
                    undeclared.append(f"{use} (src/{pkg.name}/package.xml lacks {need}{other}{fix})")
    problems = [*unknown, *foreign_nodes, *undeclared]
    assert not problems, f"{len(problems)} cross-package imports break the package boundaries:\n  " + "\n  ".join(
        problems
    )


def test_declared_cpt_dependencies_are_used():
    """A stale cpt dependency orders the build for nothing and can block a needed one (a false cycle);
    one that only test/ needs belongs in test_depend, so the package does not pull it in at run time."""
    stale = []
    for pkg in PACKAGES.values():
        run_used, test_used = set(), set()
        for path in _python_files(pkg):
            (test_used if _is_test_file(pkg, path) else run_used).update(u.top for u in _uses(path))
        for dep in sorted(pkg.declared("exec_depends", "test_depends") & PACKAGES.keys()):
            if (pkg.name, dep) in USED_WITHOUT_IMPORT or dep in run_used:
                continue
            if dep in pkg.deps["exec_depends"] and dep in test_used:
                stale.append(f"{pkg.name}: only test/ imports {dep}: make its <exec_depend> a <test_depend>")
            elif dep not in test_used:
                stale.append(f"{pkg.name}: declares {dep} but no file of it imports {dep}: drop the declaration")
    assert not stale, "package.xml declares cpt dependencies the code does not use:\n  " + "\n  ".join(stale)


def test_import_scanner_sees_every_form(tmp_path):
    """The scanner must catch the forms used in the tree, or the test above passes vacuously."""
    f = tmp_path / "setup.py"
    f.write_text(
        "import cpt_a.core\nfrom cpt_b.nodes import x\nfrom cpt_c import nodes\nfrom . import cpt_local\n"
        "def f():\n    import cpt_d\n    importlib.import_module('cpt_e.nodes.y')\n"
        "E = {'console_scripts': ['n = cpt_f.nodes.n:main']}\n"
    )
    mods = sorted(u.module for u in _uses(f))
    assert mods == ["cpt_a.core", "cpt_b.nodes", "cpt_c.nodes", "cpt_d", "cpt_e.nodes.y", "cpt_f.nodes.n"]


def _fingerprint(root: Path) -> dict[str, tuple[int, int]]:
    """(size, mtime) of every file under root but bytecode caches, which any Python run may write."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d != "__pycache__"]
        for name in filenames:
            p = Path(dirpath, name)
            st = p.lstat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return out


@pytest.mark.slow
def test_colcon_builds_the_whole_tree(tmp_path, ros_domain):
    """`make colcon`'s script into a scratch prefix: every package builds and works from the install;
    the venv (editable installs, cpt_interfaces) and build/cpt_interfaces are left as they were.
    About 30 s on an idle 2-core machine (cpt_interfaces' CMake/rosidl build is most of it)."""
    venv = Path(sys.prefix)
    watched = [venv, ROOT / "build" / "cpt_interfaces"]
    before = [_fingerprint(p) for p in watched]
    out = tmp_path / "colcon"
    t0 = time.monotonic()
    r = subprocess.run([str(ROOT / "scripts" / "colcon_build.sh"), str(venv), str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=900)
    wall = time.monotonic() - t0
    assert r.returncode == 0, f"colcon_build.sh exited {r.returncode} after {wall:.0f} s:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    for name in PACKAGES:
        assert f"Finished <<< {name}" in r.stdout, f"colcon did not build {name}:\n{r.stdout}"
        assert (out / "install" / name / "share" / name / "package.xml").is_file()
    assert f"colcon build ok: {len(PACKAGES)} packages" in r.stdout
    assert "cpt_relay_node --ros-args" in r.stdout and "clean exit on SIGINT" in r.stdout
    after = [_fingerprint(p) for p in watched]
    for path, b, a in zip(watched, before, after, strict=True):
        changed = sorted(k for k in b.keys() | a.keys() if b.get(k) != a.get(k))
        assert not changed, f"make colcon changed {path}: {changed[:10]}"
    print(f"colcon build + install check: {wall:.1f} s")


def test_no_package_holds_most_of_the_code():
    """One job per package (issue 29): a package holding more than 30 % of the code (non-test .py
    lines under src/<pkg>/<pkg>/) is doing several jobs; split it by job as cpt_bringup was."""
    lines = {name: sum(len(p.read_text().splitlines()) for p in (pkg.path / name).rglob("*.py")
                       if "__pycache__" not in p.parts)
             for name, pkg in PACKAGES.items() if (pkg.path / name).is_dir()}
    total = sum(lines.values())
    big = {n: f"{100 * v / total:.0f} %" for n, v in lines.items() if v > 0.30 * total}
    assert total > 0 and not big, f"packages over 30 % of {total} lines: {big}"

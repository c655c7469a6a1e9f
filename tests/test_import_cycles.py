"""No import cycle in the ``shoal`` package: the graph of its modules' imports of one another, read from the
source with ``ast`` (nothing is imported), has no cycle.

The package-wide check counts the imports made at module level (top-level ``import`` and ``from ...
import``, also inside a top-level ``if``/``try``/``with`` or class body, but not under ``if
TYPE_CHECKING:``), the ones that run when the module is imported; imports inside functions run later and
may close a circle. The figure modules (``shoal.plots``) have no circle even counting those.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "shoal"


def modules(src: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """``{dotted name: (file, is a package's __init__)}`` of every module under ``src/package``."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_package)
    return out


def _type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(statements, module_level: bool):
    """The import statements among ``statements``: those at module level (top level, and in top-level
    ``if``/``try``/``with`` blocks and class bodies, except under ``if TYPE_CHECKING:``), or every one
    when not ``module_level``."""
    if not module_level:
        for stmt in statements:
            yield from (n for n in ast.walk(stmt) if isinstance(n, ast.Import | ast.ImportFrom))
        return
    for stmt in statements:
        if isinstance(stmt, ast.Import | ast.ImportFrom):
            yield stmt
        elif isinstance(stmt, ast.If):
            if not _type_checking(stmt.test):
                yield from _imports(stmt.body, True)
            yield from _imports(stmt.orelse, True)
        elif isinstance(stmt, ast.Try | ast.TryStar):
            for block in (stmt.body, stmt.orelse, stmt.finalbody, *(h.body for h in stmt.handlers)):
                yield from _imports(block, True)
        elif isinstance(stmt, ast.With | ast.ClassDef):  # a class body runs at import too
            yield from _imports(stmt.body, True)


def import_graph(src: Path = SRC, package: str = PACKAGE, *, module_level: bool = True) -> dict[str, set[str]]:
    """``{module: modules of the package it imports}``. ``from a import b`` counts as importing ``a.b``
    where that is a module, else ``a``; relative imports are resolved."""
    mods = modules(src, package)
    graph = {}
    for name, (path, is_package) in mods.items():
        here = name.split(".") if is_package else name.split(".")[:-1]  # the package a relative import is in
        deps = set()
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"), str(path)).body, module_level):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = node.module or ""
                if node.level:
                    anchor = here[: len(here) - (node.level - 1)]
                    base = ".".join(anchor + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            for target in targets:
                while target and target not in mods and "." in target:  # import a.b.c of a name in a.b
                    target = target.rsplit(".", 1)[0]
                if target in mods and target != name:
                    deps.add(target)
        graph[name] = deps
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle ``[a, b, ..., a]`` of ``graph``, or ``None`` (depth-first search, in sorted order)."""
    state = dict.fromkeys(graph, 0)  # 0 new, 1 on the current path, 2 done
    path: list[str] = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt, 2) == 1:
                return path[path.index(nxt) :] + [nxt]
            if state.get(nxt) == 0:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if state[start] == 0:
            found = visit(start)
            if found:
                return found
    return None


def test_no_module_level_import_cycle_in_shoal():
    graph = import_graph()
    assert len(graph) > 50 and "shoal.plots.paper" in graph  # the whole package was read
    cycle = find_cycle(graph)
    assert cycle is None, "module-level import cycle: " + " -> ".join(cycle)


def test_the_figure_modules_have_no_circle_even_inside_functions():
    graph = import_graph(module_level=False)
    inside = "shoal.plots"
    plots = {m: {d for d in deps if d.startswith(inside)} for m, deps in graph.items() if m.startswith(inside)}
    for module in ("shoal.plots.paper", "shoal.plots.currents"):
        assert "shoal.plots.common" in plots[module]
    cycle = find_cycle(plots)
    assert cycle is None, "import cycle among the figure modules: " + " -> ".join(cycle)


def _package(tmp_path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = tmp_path / "pkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


@pytest.mark.parametrize(
    ("files", "cycle"),
    [
        (  # absolute, via a name of a subpackage's __init__
            {"__init__.py": "", "a.py": "from pkg.sub import thing\n",
             "sub/__init__.py": "from pkg.sub.b import thing\n", "sub/b.py": "import pkg.a\nthing = 1\n"},
            ["pkg.a", "pkg.sub", "pkg.sub.b", "pkg.a"],
        ),
        (  # relative, in a top-level try
            {"__init__.py": "", "a.py": "from . import b\n",
             "b.py": "try:\n    from .a import x\nexcept ImportError:\n    pass\n"},
            ["pkg.a", "pkg.b", "pkg.a"],
        ),
        # inside a function, or only for the type checker: no cycle at import
        ({"__init__.py": "", "a.py": "import pkg.b\n", "b.py": "def f():\n    import pkg.a\n"}, None),
        (
            {"__init__.py": "", "a.py": "import pkg.b\n",
             "b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import pkg.a\n"},
            None,
        ),
    ],
)  # fmt: skip
def test_the_check_finds_a_cycle_and_names_it(tmp_path, files, cycle):
    assert find_cycle(import_graph(_package(tmp_path, files), "pkg")) == cycle

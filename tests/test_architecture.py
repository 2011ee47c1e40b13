"""The code's structure: no package imports another that imports it back; only the UI imports viser;
no test module imports another (what tests share lives in a ``conftest.py`` or ``tests/support/``).

A cycle between packages (``app.robot`` <-> ``app.tasks``, say) makes every module of
both load together and hides which concept rests on which; the core must run without
a browser. Read from the source (imports as written), so a new cycle fails here, in
``make test``, the moment it is written.
"""

from __future__ import annotations

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"
TESTS = Path(__file__).resolve().parent
UI_ONLY = ("viser",)  # imported only under app/ui/ (and by the console's benchmark, which drives it)
MAY_IMPORT_UI = ("app.ui", "app.bench")


def _module(path: Path) -> str:
    parts = path.relative_to(APP.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _unit(module: str) -> str:
    """The package (or top-level module) a module belongs to: app.robot.ik -> app.robot."""
    return ".".join(module.split(".")[:2])


def _imports() -> dict[str, set[str]]:
    """Module -> the modules it imports (absolute imports; ``from . import`` made absolute)."""
    out: dict[str, set[str]] = {}
    for path in APP.rglob("*.py"):
        mod, names = _module(path), set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                if node.level:
                    base = mod.split(".")[: -node.level + (1 if path.name == "__init__.py" else 0) or None]
                    names.add(".".join([*base, node.module]))
                else:
                    names.add(node.module)
        out[mod] = names
    return out


def _package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for mod, names in _imports().items():
        src = _unit(mod)
        for n in names:
            if n.startswith("app.") and _unit(n) != src:
                graph.setdefault(src, set()).add(_unit(n))
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one package (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(set(graph) | {w for ws in graph.values() for w in ws}):
        if v not in index:
            visit(v)
    return found


def test_no_package_imports_one_that_imports_it_back():
    graph = _package_graph()
    cycles = _cycles(graph)
    detail = [f"{a} -> {b}" for c in cycles for a in c for b in c if b in graph.get(a, ())]
    assert not cycles, f"package cycles {cycles}: {detail}"


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_only_the_ui_imports_viser():
    offenders = sorted(
        mod
        for mod, names in _imports().items()
        if not mod.startswith(MAY_IMPORT_UI) and any(n.split(".")[0] in UI_ONLY for n in names)
    )
    assert offenders == [], f"these core modules import viser: {offenders}"


def _test_module_imports(root: Path) -> list[str]:
    """``file -> module`` for each ``test_*.py`` below ``root`` that imports a ``test_*`` module."""
    found = []
    for path in sorted(root.rglob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                names = [base] if base else []
                names += [f"{base}.{a.name}" if base else a.name for a in node.names]  # from x import test_y
            found += [
                f"{path.relative_to(root)} -> {n}" for n in names if n.split(".")[-1].startswith("test_")
            ]
    return found


def test_no_test_module_imports_another():
    offenders = _test_module_imports(TESTS)
    assert offenders == [], f"move what these share into a conftest.py fixture: {offenders}"


def test_the_test_import_check_finds_one(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "test_a.py").write_text("from tests.pkg.test_b import helper\n")
    (tmp_path / "pkg" / "test_c.py").write_text("from tests.pkg import test_b\nimport tests.support.sim\n")
    (tmp_path / "pkg" / "test_b.py").write_text("from tests.engine.conftest import Person\n")
    assert _test_module_imports(tmp_path) == [
        "pkg/test_a.py -> tests.pkg.test_b",
        "pkg/test_c.py -> tests.pkg.test_b",
    ]

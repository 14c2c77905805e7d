"""No import circle among the library's modules (issue 23).

The imports are read from the source with :mod:`ast`, without importing anything: every
``import`` and ``from ... import`` of a ``workbench`` module, absolute or relative, resolved to
the module it loads (``from . import x`` names the submodule ``x`` when there is one, else the
package). An import runs at *module level* when it is outside every function (class bodies and
module-level ``if``/``try`` count; ``if TYPE_CHECKING:`` blocks do not); an import inside a
function is *lazy* and runs at the first call.

* Module level: no cycle, counting also the package ``__init__`` that importing ``a.b.c``
  runs first (``a.b``, unless the importer is inside it). A cycle here makes the outcome depend
  on which module is imported first.
* Counting the lazy imports as well: no cycle either, except the edges in
  :data:`ALLOWED_LAZY`, each with its reason. A lazy import that only dodges a cycle hides a
  dependency running the wrong way; what is left is listed there.

Imports through ``importlib.import_module`` with a string (``workbench.__getattr__``'s lazy
attributes) are not counted.
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "workbench"

#: Lazy imports allowed to close a cycle: (importer, imported module) -> why.
ALLOWED_LAZY = {
    ("workbench.controllers.state_feedback", "workbench.design.statefb"):
        "StateFeedback.lqr(), a deprecated alias of workbench.design.lqr (which builds a "
        "StateFeedback); the edge goes with the alias",
    ("workbench.controllers.linear_part", "workbench.linear.controller_loop"):
        "LinearPart.loop_analysis(), a convenience method of the controllers' linear-part "
        "mixin that calls the loop analysis, which itself analyses controllers (as "
        "python-control's LTI methods call its plotting modules)",
    ("workbench.linear.loop", "workbench.linear.controller_loop"):
        "linear.loop's __getattr__: the names that moved to linear.controller_loop (issue 23) "
        "stay importable from their old module",
    ("workbench.symbolic.centre", "workbench.symbolic"):
        "derive_centre(), the continuous centre's checks on the whole derivation "
        "(workbench.symbolic.derive), kept beside the leak law that symbolic.model uses",
    ("workbench.symbolic.centre", "workbench.symbolic.model"):
        "the same derive_centre() (the valve sides, symbolic.model.SIDES)",
    ("workbench.export._cli", "workbench.cli"):
        "the export subcommands use the CLI's private helpers (its errors, controller and "
        "parameter loading); moving those into a module of their own edits cli.py, which "
        "other branches rework",
}


@dataclass(frozen=True)
class Import:
    """One import of a library module: who, what, where, and whether inside a function."""
    importer: str
    target: str
    line: int
    lazy: bool


def modules(root: Path = ROOT, package: str = PACKAGE) -> dict:
    """Module name -> (path, is_package) of every module of `package` under `root`."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_pkg)
    return out


def _is_type_checking(test) -> bool:
    return ((isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
            or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


class _Collector(ast.NodeVisitor):
    def __init__(self, name, is_pkg, known, package):
        self.name, self.is_pkg, self.known, self.package = name, is_pkg, known, package
        self.depth = 0
        self.found: list[Import] = []

    def visit_FunctionDef(self, node):
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_AsyncFunctionDef = visit_FunctionDef
    visit_Lambda = visit_FunctionDef

    def visit_If(self, node):
        if _is_type_checking(node.test):          # never runs: only the else branch counts
            for child in node.orelse:
                self.visit(child)
        else:
            self.generic_visit(node)

    def _add(self, target, node):
        if target == self.package or target.startswith(self.package + "."):
            self.found.append(Import(self.name, target, node.lineno, self.depth > 0))

    def visit_Import(self, node):
        for alias in node.names:
            self._add(alias.name, node)

    def visit_ImportFrom(self, node):
        if node.level:
            base = self.name.split(".") if self.is_pkg else self.name.split(".")[:-1]
            base = base[:len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        for alias in node.names:
            sub = f"{target}.{alias.name}"
            self._add(sub if sub in self.known else target, node)


def imports(root: Path = ROOT, package: str = PACKAGE) -> list:
    """Every import of a `package` module by a `package` module (:class:`Import`)."""
    mods = modules(root, package)
    out = []
    for name, (path, is_pkg) in mods.items():
        c = _Collector(name, is_pkg, mods, package)
        c.visit(ast.parse(path.read_text(), filename=str(path)))
        out += c.found
    return out


def _ancestors(target: str, importer: str) -> list:
    """The packages importing `target` runs first and `importer` is not inside."""
    parts = target.split(".")
    out = []
    for k in range(1, len(parts)):
        anc = ".".join(parts[:k])
        if not (importer == anc or importer.startswith(anc + ".")):
            out.append(anc)
    return out


def graph(found, lazy: bool = False, parents: bool = False, allowed=()) -> dict:
    """Module -> the modules it imports: module-level imports, and the lazy ones if `lazy`
    (except the (importer, target) pairs in `allowed`); with `parents`, also the packages an
    import runs first."""
    g: dict = {}
    for imp in found:
        if imp.lazy and (not lazy or (imp.importer, imp.target) in allowed):
            continue
        targets = [imp.target] + (_ancestors(imp.target, imp.importer) if parents else [])
        g.setdefault(imp.importer, set()).update(t for t in targets if t != imp.importer)
    return g


def find_cycle(g: dict) -> list:
    """One cycle of `g` as [m0, m1, ..., m0], or [] when there is none."""
    WHITE, GREY, BLACK = 0, 1, 2
    colour = {}
    for start in sorted(g):
        if colour.get(start, WHITE) != WHITE:
            continue
        stack = [(start, iter(sorted(g.get(start, ()))))]
        path = [start]
        colour[start] = GREY
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                colour[node] = BLACK
                stack.pop()
                path.pop()
            elif colour.get(nxt, WHITE) == GREY:
                return path[path.index(nxt):] + [nxt]
            elif colour.get(nxt, WHITE) == WHITE:
                colour[nxt] = GREY
                stack.append((nxt, iter(sorted(g.get(nxt, ())))))
                path.append(nxt)
    return []


def _describe(cycle, found, lazy_ok: bool) -> str:
    """The cycle with the import lines that close it."""
    lines = []
    for a, b in zip(cycle, cycle[1:]):
        where = [f"{'lazy ' if i.lazy else ''}line {i.line}" for i in found
                 if i.importer == a and (i.target == b or b in _ancestors(i.target, a))
                 and (lazy_ok or not i.lazy)]
        lines.append(f"  {a} -> {b} ({', '.join(where)})")
    return " -> ".join(cycle) + "\n" + "\n".join(lines)


@pytest.fixture(scope="module")
def found():
    return imports()


def test_no_cycle_among_module_level_imports(found):
    cycle = find_cycle(graph(found, parents=True))
    assert cycle == [], "import cycle at module level:\n" + _describe(cycle, found, False)


def test_no_cycle_counting_the_lazy_imports(found):
    cycle = find_cycle(graph(found, lazy=True, allowed=ALLOWED_LAZY))
    assert cycle == [], ("import cycle through imports inside functions (break it, or list the "
                         "edge in ALLOWED_LAZY with the reason):\n" + _describe(cycle, found, True))


def test_every_allowed_lazy_import_still_exists_and_closes_a_cycle(found):
    """ALLOWED_LAZY does not go stale: each edge is a lazy import that closes a cycle."""
    lazy = {(i.importer, i.target) for i in found if i.lazy}
    assert [e for e in ALLOWED_LAZY if e not in lazy] == []
    for edge in ALLOWED_LAZY:
        g = graph(found, lazy=True, allowed=set(ALLOWED_LAZY) - {edge})
        assert find_cycle(g), f"{edge} closes no cycle any more: drop it from ALLOWED_LAZY"


# ------------------------------------------------------------------ the walker itself
def _write(root: Path, files: dict) -> None:
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)


def test_the_walker_resolves_relative_imports_and_finds_cycles(tmp_path):
    _write(tmp_path, {
        "pkg/__init__.py": "from . import a\n",
        "pkg/a.py": "from . import b\nfrom .sub import c\n",
        "pkg/b.py": "import os\nfrom .sub.c import X\n",
        "pkg/sub/__init__.py": "",
        "pkg/sub/c.py": ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                         "    from ..a import Y\n"
                         "def f():\n    from .. import b\n    from ..a import Z\n"),
    })
    found = imports(tmp_path, "pkg")
    top = {(i.importer, i.target) for i in found if not i.lazy}
    assert top == {("pkg", "pkg.a"), ("pkg.a", "pkg.b"), ("pkg.a", "pkg.sub.c"),
                   ("pkg.b", "pkg.sub.c")}
    lazy = {(i.importer, i.target) for i in found if i.lazy}
    assert lazy == {("pkg.sub.c", "pkg.b"), ("pkg.sub.c", "pkg.a")}
    assert find_cycle(graph(found, parents=True)) == []
    cycle = find_cycle(graph(found, lazy=True))
    assert cycle[0] == cycle[-1] and "pkg.sub.c" in cycle
    assert find_cycle(graph(found, lazy=True, allowed={("pkg.sub.c", "pkg.b"),
                                                       ("pkg.sub.c", "pkg.a")})) == []


def test_the_walker_counts_the_package_an_import_runs_first(tmp_path):
    """``pkg.x`` importing ``pkg.sub.y`` runs ``pkg/sub/__init__``, which imports ``pkg.x``."""
    _write(tmp_path, {"pkg/__init__.py": "", "pkg/x.py": "import pkg.sub.y\n",
                      "pkg/sub/__init__.py": "from .. import x\n", "pkg/sub/y.py": ""})
    found = imports(tmp_path, "pkg")
    assert find_cycle(graph(found)) == []
    assert find_cycle(graph(found, parents=True)) == ["pkg.sub", "pkg.x", "pkg.sub"]

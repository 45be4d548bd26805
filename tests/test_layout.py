"""The package's layout, read from its source with ``ast``: the import graph and sizes.

Every ``import`` and ``from ... import`` of every module under ``src/rmin_pin`` is read,
at module level, inside functions (lazy) and under ``if TYPE_CHECKING:`` (type only),
relative imports resolved, plus ``importlib.import_module("...")`` with a literal name.
The checks:

(a) no import cycle among the modules, counting the imports run when a module is
    imported (module level, not lazy, not type only);
(b) no private name (``_x``, or a private module) imported from another subpackage;
(c) no module over 600 lines, except ``dynamics/lagrange.py``;
(d) no import up the layer order :data:`LAYERS` (module level, lazy or type only); the
    top-level ``rmin_pin/__init__.py`` is the facade: it may import anything, and it
    sits above every layer (importing it depends on the whole package);
(e) inside a subpackage split into rooms (:data:`SUBLAYERS`, e.g. ``impact``: contact <-
    scenario <- studies), no import up the rooms' order (any kind); the subpackage's own
    ``__init__.py`` is its facade and sits above its rooms.

The checker is tested on small synthetic trees (``test_checker_*``); the real tree is
checked by ``test_package_*``.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "rmin_pin"
#: Layer order: a module may import its own layer and the ones before it.
LAYERS = (
    "errors",
    "files",
    "stored",
    # where parallel jobs run (Dask client, LocalCluster, process pool): below statics
    # (the workspace), impact (the campaign) and explore, which all use it; it imports
    # only errors
    "executor",
    "robots",
    "core",
    "statics",
    "dynamics",
    "mechanism",
    "control",
    "safety",
    "impact",
    "explore",
    "viz",
    "report",
    "cli",
)
#: Rooms of a subpackage, in order: a module may import its own room and the ones before.
SUBLAYERS = {"impact": ("contact", "scenario", "studies")}
MAX_LINES = 600
LONG_MODULES = frozenset({f"{PACKAGE}.dynamics.lagrange"})  #: exempt from MAX_LINES


# --------------------------------------------------------------------------- reader
@dataclass(frozen=True)
class Import:
    """One import of a package module by a module of the package.

    ``target`` is the module imported (``from rmin_pin.statics import kkt`` imports the
    module ``rmin_pin.statics.kkt``); ``name`` the name taken from it by a
    ``from target import name`` that is not a submodule (None otherwise).
    """

    importer: str
    target: str
    name: str | None
    line: int
    lazy: bool  # inside a function: runs when the function is called
    type_only: bool  # under ``if TYPE_CHECKING:``: never runs

    @property
    def at_import(self) -> bool:
        """Whether it runs when the importer is imported."""
        return not (self.lazy or self.type_only)

    def describe(self) -> str:
        what = self.target if self.name is None else f"{self.target}.{self.name}"
        kind = ", lazy" if self.lazy else ", TYPE_CHECKING" if self.type_only else ""
        return f"{self.importer} imports {what} (line {self.line}{kind})"


@dataclass(frozen=True)
class Module:
    name: str
    path: Path
    lines: int
    imports: tuple[Import, ...]


def module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


class ImportReader(ast.NodeVisitor):
    """Collects the package imports of one module, with their context."""

    def __init__(self, name: str, is_package: bool, modules: frozenset[str]) -> None:
        self.name = name
        self.package = name if is_package else name.rpartition(".")[0]
        self.modules = modules
        self.depth = 0  # functions entered
        self.type_only = 0  # ``if TYPE_CHECKING:`` bodies entered
        self.found: list[Import] = []

    def add(self, target: str, name: str | None, node: ast.AST) -> None:
        if target == PACKAGE or target.startswith(PACKAGE + "."):
            self.found.append(
                Import(self.name, target, name, node.lineno, self.depth > 0, self.type_only > 0)
            )

    def visit_function(self, node: ast.AST) -> None:
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = visit_function

    def visit_If(self, node: ast.If) -> None:
        if not is_type_checking(node.test):
            self.generic_visit(node)
            return
        self.type_only += 1
        for stmt in node.body:
            self.visit(stmt)
        self.type_only -= 1
        for stmt in node.orelse:  # the else branch runs
            self.visit(stmt)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self.add(alias.name, None, node)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            base = self.package.split(".")
            if node.level > 1:
                base = base[: -(node.level - 1)]
            base = ".".join(base + ([node.module] if node.module else []))
        else:
            base = node.module or ""
        for alias in node.names:
            sub = f"{base}.{alias.name}"
            if sub in self.modules:
                self.add(sub, None, node)
            else:
                self.add(base, alias.name, node)

    def visit_Call(self, node: ast.Call) -> None:
        f = node.func
        if (
            (isinstance(f, ast.Attribute) and f.attr == "import_module")
            or (isinstance(f, ast.Name) and f.id == "import_module")
        ) and (node.args and isinstance(node.args[0], ast.Constant)):
            if isinstance(node.args[0].value, str):
                self.add(node.args[0].value, None, node)
        self.generic_visit(node)


def read_package(src: Path, package: str = PACKAGE) -> dict[str, Module]:
    """Every module of ``src/<package>`` with its package imports, by module name."""
    paths = sorted((src / package).rglob("*.py"))
    names = {module_name(p, src): p for p in paths}
    known = frozenset(names)
    out = {}
    for name, path in names.items():
        text = path.read_text(encoding="utf-8")
        reader = ImportReader(name, path.name == "__init__.py", known)
        reader.visit(ast.parse(text, filename=str(path)))
        out[name] = Module(name, path, len(text.splitlines()), tuple(reader.found))
    return out


# --------------------------------------------------------------------------- checks
def subpackage(module: str) -> str | None:
    """``rmin_pin.statics.kkt`` -> ``statics``; ``rmin_pin.errors`` -> ``errors``; the
    facade ``rmin_pin`` -> None."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of a directed graph (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def shortest_cycle(graph: dict[str, set[str]], start: str, within: set[str]) -> list[str]:
    """Shortest path start -> ... -> start inside ``within`` (breadth first)."""
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & within):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [*reversed(path), start]
                if w not in parent:
                    parent[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"{start} is on no cycle")  # pragma: no cover


def import_cycles(modules: dict[str, Module]) -> list[str]:
    """(a) One message per cycle of imports run at import time, naming its modules."""
    graph: dict[str, set[str]] = {name: set() for name in modules}
    line: dict[tuple[str, str], int] = {}
    for m in modules.values():
        for imp in m.imports:
            if imp.at_import and imp.target in modules and imp.target != m.name:
                graph[m.name].add(imp.target)
                line.setdefault((m.name, imp.target), imp.line)
    failures = []
    for component in strongly_connected(graph):
        if len(component) < 2:
            continue
        cycle = shortest_cycle(graph, component[0], set(component))
        steps = " -> ".join(
            f"{a} (line {line[a, b]})" for a, b in zip(cycle[:-1], cycle[1:], strict=True)
        )
        others = sorted(set(component) - set(cycle))
        extra = f"; the cycle's component also holds {', '.join(others)}" if others else ""
        failures.append(f"import cycle: {steps} -> {cycle[-1]}{extra}")
    return failures


def private_imports(modules: dict[str, Module]) -> list[str]:
    """(b) Private names and private modules imported from another subpackage."""
    failures = []
    for m in modules.values():
        for imp in m.imports:
            if subpackage(imp.target) == subpackage(m.name):
                continue
            parts = imp.target.split(".")[1:] + ([imp.name] if imp.name else [])
            private = [p for p in parts if is_private(p)]
            if private:
                failures.append(
                    f"private name {', '.join(private)} across subpackages: {imp.describe()}"
                )
    return failures


def long_modules(modules: dict[str, Module], max_lines: int = MAX_LINES) -> list[str]:
    """(c) Modules over ``max_lines`` lines, except :data:`LONG_MODULES`."""
    return [
        f"{m.name} ({m.path.name}) has {m.lines} lines > {max_lines}"
        for m in modules.values()
        if m.lines > max_lines and m.name not in LONG_MODULES
    ]


def layer_rank(module: str) -> int | None:
    """Position of a module's subpackage in :data:`LAYERS`; the facade is above all."""
    sub = subpackage(module)
    if sub is None:
        return len(LAYERS)
    return LAYERS.index(sub) if sub in LAYERS else None


def upward_imports(modules: dict[str, Module]) -> list[str]:
    """(d) Imports of a higher layer by a lower one (any kind), and unknown layers."""
    failures = []
    for m in modules.values():
        if m.name == PACKAGE:
            continue  # the facade may import anything
        rank = layer_rank(m.name)
        if rank is None:
            failures.append(f"{m.name}: subpackage {subpackage(m.name)!r} is not in {LAYERS}")
            continue
        for imp in m.imports:
            target_rank = layer_rank(imp.target)
            if target_rank is None:
                failures.append(
                    f"{imp.describe()}: subpackage {subpackage(imp.target)!r} is not in the "
                    "layer order"
                )
            elif target_rank > rank:
                above = "the facade" if target_rank == len(LAYERS) else LAYERS[target_rank]
                failures.append(f"upward import: {imp.describe()}: {LAYERS[rank]} is below {above}")
    return failures


def sublayer_rank(module: str, order: tuple[str, ...]) -> int | None:
    """Position of a module's room (``rmin_pin.impact.scenario.run`` -> ``scenario``) in
    ``order``; the subpackage's facade (``rmin_pin.impact``) is above all its rooms."""
    parts = module.split(".")
    if len(parts) == 2:
        return len(order)
    return order.index(parts[2]) if parts[2] in order else None


def inner_upward_imports(
    modules: dict[str, Module], sublayers: dict[str, tuple[str, ...]] = SUBLAYERS
) -> list[str]:
    """(e) Imports up the rooms of a subpackage (any kind), and modules in no room."""
    failures = []
    for m in modules.values():
        sub = subpackage(m.name)
        if sub not in sublayers or m.name == f"{PACKAGE}.{sub}":
            continue  # not split into rooms, or the subpackage's facade
        order = sublayers[sub]
        rank = sublayer_rank(m.name, order)
        if rank is None:
            failures.append(f"{m.name}: not in a room of {sub} {order}")
            continue
        for imp in m.imports:
            if subpackage(imp.target) != sub:
                continue
            target_rank = sublayer_rank(imp.target, order)
            if target_rank is not None and target_rank > rank:
                above = f"the {sub} facade" if target_rank == len(order) else order[target_rank]
                failures.append(
                    f"upward import inside {sub}: {imp.describe()}: {order[rank]} is below {above}"
                )
    return failures


CHECKS = (import_cycles, private_imports, long_modules, upward_imports, inner_upward_imports)


# ------------------------------------------------------------ checker on synthetic trees
def synthetic(tmp_path: Path, files: dict[str, str]) -> dict[str, Module]:
    """Write ``files`` (path under rmin_pin/ -> source) as a package tree and read it."""
    root = tmp_path / "src"
    for rel, text in files.items():
        path = root / PACKAGE / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    for directory in [root / PACKAGE, *(root / PACKAGE).rglob("*")]:
        if directory.is_dir() and not (directory / "__init__.py").exists():
            (directory / "__init__.py").write_text("")
    return read_package(root)


def triples(imports: Iterable[Import]) -> set[tuple]:
    return {(i.importer, i.target, i.name, i.lazy, i.type_only) for i in imports}


def test_checker_reads_every_kind_of_import(tmp_path):
    tree = synthetic(
        tmp_path,
        {
            "errors.py": "",
            "statics/__init__.py": "from .equilibrium import solve\nFoo = 1\n",
            "statics/kkt.py": (
                "import numpy as np\n"
                "import rmin_pin.core.robot\n"
                "from ..errors import ModelError\n"
                "from . import equilibrium\n"
                "from rmin_pin.statics import Foo\n"
                "import typing\n"
                "if typing.TYPE_CHECKING:\n"
                "    from rmin_pin.core import robot\n"
                "else:\n"
                "    import rmin_pin.errors\n"
                "class K:\n"
                "    from rmin_pin.core.robot import Robot\n"
                "    def f(self):\n"
                "        from rmin_pin.viz import plot\n"
                "        import importlib\n"
                "        return importlib.import_module('rmin_pin.core')\n"
            ),
            "statics/equilibrium.py": "def solve():\n    from .kkt import K\n",
            "core/robot.py": "",
            "viz/plot.py": "",
        },
    )
    S = "rmin_pin.statics"
    assert triples(tree[f"{S}.kkt"].imports) == {
        (f"{S}.kkt", "rmin_pin.core.robot", None, False, False),
        (f"{S}.kkt", "rmin_pin.errors", "ModelError", False, False),
        (f"{S}.kkt", f"{S}.equilibrium", None, False, False),
        (f"{S}.kkt", S, "Foo", False, False),
        (f"{S}.kkt", "rmin_pin.core.robot", None, False, True),
        (f"{S}.kkt", "rmin_pin.errors", None, False, False),
        (f"{S}.kkt", "rmin_pin.core.robot", "Robot", False, False),
        (f"{S}.kkt", "rmin_pin.viz.plot", None, True, False),
        (f"{S}.kkt", "rmin_pin.core", None, True, False),
    }
    assert triples(tree[S].imports) == {(S, f"{S}.equilibrium", "solve", False, False)}
    assert triples(tree[f"{S}.equilibrium"].imports) == {
        (f"{S}.equilibrium", f"{S}.kkt", "K", True, False)
    }
    assert tree[f"{S}.kkt"].lines == 16
    assert set(tree) == {
        "rmin_pin",
        "rmin_pin.errors",
        S,
        f"{S}.kkt",
        f"{S}.equilibrium",
        "rmin_pin.core",
        "rmin_pin.core.robot",
        "rmin_pin.viz",
        "rmin_pin.viz.plot",
    }


CLEAN = {
    "__init__.py": "from rmin_pin.cli.main import run\nfrom rmin_pin.statics.kkt import solve\n",
    "errors.py": "",
    "statics/kkt.py": (
        "from rmin_pin.errors import ModelError\ndef _solve():\n    pass\nsolve = _solve\n"
    ),
    "statics/equilibrium.py": "from rmin_pin.statics.kkt import _solve\n",
    "control/law.py": (
        "from rmin_pin.statics import equilibrium\ndef f():\n    from rmin_pin.control import law\n"
    ),
    "cli/main.py": "from rmin_pin.control.law import f\ndef run():\n    pass\n",
    "dynamics/lagrange.py": "\n" * (MAX_LINES + 300),
    "dynamics/reduced.py": "\n" * MAX_LINES,
}


def test_checker_passes_a_clean_tree(tmp_path):
    tree = synthetic(tmp_path, CLEAN)
    for check in CHECKS:
        assert check(tree) == [], check.__name__


def test_checker_finds_and_names_an_import_cycle(tmp_path):
    tree = synthetic(
        tmp_path,
        {
            **CLEAN,
            "statics/kkt.py": "import rmin_pin.statics.equilibrium\n",
            # a -> b -> c -> a across modules, and a lazy and a type-only back edge
            "robots/a.py": "from rmin_pin.robots import b\n",
            "robots/b.py": "\nimport rmin_pin.robots.c\n",
            "robots/c.py": (
                "from typing import TYPE_CHECKING\n"
                "from rmin_pin.robots.a import X\n"
                "if TYPE_CHECKING:\n    from rmin_pin.robots import d\n"
            ),
            "robots/d.py": "import rmin_pin.robots.c\n",
            "robots/e.py": "def f():\n    import rmin_pin.robots.a\n",
        },
    )
    assert sorted(import_cycles(tree)) == [
        "import cycle: rmin_pin.robots.a (line 1) -> rmin_pin.robots.b (line 2) -> "
        "rmin_pin.robots.c (line 2) -> rmin_pin.robots.a",
        "import cycle: rmin_pin.statics.equilibrium (line 1) -> rmin_pin.statics.kkt "
        "(line 1) -> rmin_pin.statics.equilibrium",
    ]


def test_checker_finds_a_private_import_across_subpackages(tmp_path):
    tree = synthetic(
        tmp_path,
        {
            **CLEAN,
            "statics/_helpers.py": "",
            "dynamics/reduced.py": (
                "from rmin_pin.statics.kkt import _solve, solve\n"
                "from rmin_pin import __version__\n"
                "def f():\n    from rmin_pin.statics import _helpers\n"
            ),
        },
    )
    assert sorted(private_imports(tree)) == [
        "private name _helpers across subpackages: rmin_pin.dynamics.reduced imports "
        "rmin_pin.statics._helpers (line 4, lazy)",
        "private name _solve across subpackages: rmin_pin.dynamics.reduced imports "
        "rmin_pin.statics.kkt._solve (line 1)",
    ]


def test_checker_finds_a_long_module(tmp_path):
    tree = synthetic(tmp_path, {**CLEAN, "statics/kkt.py": "x = 1\n" * (MAX_LINES + 1)})
    assert long_modules(tree) == [f"rmin_pin.statics.kkt (kkt.py) has {MAX_LINES + 1} lines > 600"]


def test_checker_finds_an_upward_import(tmp_path):
    tree = synthetic(
        tmp_path,
        {
            **CLEAN,
            "statics/kkt.py": (
                "from typing import TYPE_CHECKING\n"
                "from rmin_pin.control.law import f\n"
                "if TYPE_CHECKING:\n    from rmin_pin.viz import plot\n"
                "def g():\n    from rmin_pin import load\n"
            ),
            "viz/plot.py": "",
            "extras/tool.py": "",
            "errors.py": "import rmin_pin.extras.tool\n",
        },
    )
    assert sorted(upward_imports(tree)) == [
        "rmin_pin.errors imports rmin_pin.extras.tool (line 1): subpackage 'extras' is not in "
        "the layer order",
        f"rmin_pin.extras.tool: subpackage 'extras' is not in {LAYERS}",
        f"rmin_pin.extras: subpackage 'extras' is not in {LAYERS}",
        "upward import: rmin_pin.statics.kkt imports rmin_pin.control.law.f (line 2): statics "
        "is below control",
        "upward import: rmin_pin.statics.kkt imports rmin_pin.load (line 6, lazy): statics is "
        "below the facade",
        "upward import: rmin_pin.statics.kkt imports rmin_pin.viz.plot (line 4, "
        "TYPE_CHECKING): statics is below viz",
    ]


def test_checker_passes_rooms_imported_downwards(tmp_path):
    tree = synthetic(
        tmp_path,
        {
            **CLEAN,
            "impact/__init__.py": "from rmin_pin.impact.studies.campaign import run\n",
            "impact/contact/foam.py": "from rmin_pin.impact.contact import ifmd\n",
            "impact/contact/ifmd.py": "from rmin_pin.errors import ModelError\n",
            "impact/scenario/run.py": "from rmin_pin.impact.contact.foam import law\n",
            "impact/studies/campaign.py": (
                "from rmin_pin.impact.scenario import run\n"
                "def f():\n    from rmin_pin.impact.contact import ifmd\n"
            ),
        },
    )
    assert inner_upward_imports(tree) == []
    assert upward_imports(tree) == []


def test_checker_finds_an_upward_import_between_rooms(tmp_path):
    tree = synthetic(
        tmp_path,
        {
            **CLEAN,
            "impact/contact/foam.py": "from rmin_pin.impact.scenario.run import simulate\n",
            "impact/scenario/run.py": (
                "from typing import TYPE_CHECKING\n"
                "if TYPE_CHECKING:\n    from rmin_pin.impact.studies import campaign\n"
                "def f():\n    from rmin_pin.impact import simulate\n"
            ),
            "impact/studies/campaign.py": "from rmin_pin.impact.contact import foam\n",
            "impact/loose.py": "",
        },
    )
    order = SUBLAYERS["impact"]
    assert sorted(inner_upward_imports(tree)) == [
        f"rmin_pin.impact.loose: not in a room of impact {order}",
        "upward import inside impact: rmin_pin.impact.contact.foam imports "
        "rmin_pin.impact.scenario.run.simulate (line 1): contact is below scenario",
        "upward import inside impact: rmin_pin.impact.scenario.run imports "
        "rmin_pin.impact.simulate (line 5, lazy): scenario is below the impact facade",
        "upward import inside impact: rmin_pin.impact.scenario.run imports "
        "rmin_pin.impact.studies.campaign (line 3, TYPE_CHECKING): scenario is below studies",
    ]


# --------------------------------------------------------------------------- real tree
@pytest.fixture(scope="module")
def package() -> dict[str, Module]:
    return read_package(SRC)


def test_package_reader_sees_every_module(package):
    files = sorted((SRC / PACKAGE).rglob("*.py"))
    assert len(package) == len(files) > 50
    assert sum(len(m.imports) for m in package.values()) > 100


def test_package_has_no_import_cycle(package):
    failures = import_cycles(package)
    assert not failures, "\n".join(failures)


def test_package_imports_no_private_name_across_subpackages(package):
    failures = private_imports(package)
    assert not failures, "\n".join(failures)


def test_package_modules_are_at_most_600_lines(package):
    failures = long_modules(package)
    assert not failures, "\n".join(failures)


def test_package_imports_only_down_the_layers(package):
    failures = upward_imports(package)
    assert not failures, "\n".join(failures)


def test_package_imports_only_down_the_rooms(package):
    assert set(SUBLAYERS) <= set(LAYERS)
    for sub, order in SUBLAYERS.items():  # every room is a folder of the subpackage
        assert all((SRC / PACKAGE / sub / room / "__init__.py").is_file() for room in order)
    failures = inner_upward_imports(package)
    assert not failures, "\n".join(failures)

"""The package's shape, read from its source with ``ast`` (nothing is imported or run).

* no import circle between modules (every import counts, in functions too, except under
  ``if TYPE_CHECKING:``);
* no module over :data:`MAX_MODULE_LINES` lines;
* the simulator's outcome codes defined in exactly one file;
* no private name (``_x``) imported from, or read off, a module of another package;
* at most :data:`MAX_TOP_LEVEL_MODULES` plain modules directly in ``ompl_terrain/`` (the rest
  live in the package of their floor: docs/development/architecture.md).

Each detector is also run on a small package written to ``tmp_path`` that breaks its rule,
so a detector that finds nothing cannot pass unnoticed. Run the checks on another checkout
with ``OMPL_TERRAIN_ARCH_ROOT=<checkout>/ompl_terrain``.
"""

from __future__ import annotations

import ast
import os
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(os.environ.get("OMPL_TERRAIN_ARCH_ROOT",
                                   Path(__file__).resolve().parent.parent / "ompl_terrain"))
MAX_MODULE_LINES = 700
MAX_TOP_LEVEL_MODULES = 6  # e.g. __init__, __main__, errors, resources
OUTCOME_CODES = ("OK", "STALL", "OBSTACLE", "OFF_MAP", "INVALID_CELL", "CANNOT_STOP", "RUNAWAY",
                 "LATERAL", "TIP_OVER", "STEP", "SURFACE_CAP")

# Known offenders this change could not fix (their modules are being rewritten in parallel);
# the lead empties this list. Entries are (importing module, imported module, private name).
KNOWN_PRIVATE_IMPORTS: set[tuple[str, str, str]] = set()


@dataclass(frozen=True)
class Module:
    name: str  # dotted, e.g. "ompl_terrain.vehicle.status"
    path: Path
    tree: ast.Module
    is_package: bool  # an __init__.py

    @property
    def package(self) -> str:
        """The package the module belongs to (a package's __init__ belongs to itself)."""
        return self.name if self.is_package else self.name.rpartition(".")[0]


def load_modules(root: Path) -> dict[str, Module]:
    """Every module under ``root`` (a package folder), parsed."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).with_suffix("")
        parts = list(rel.parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        name = ".".join(parts)
        out[name] = Module(name, path, ast.parse(path.read_text(), str(path)), is_package)
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def runtime_imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement, at any depth, except those under ``if TYPE_CHECKING:``."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for stmt in child.orelse:
                    visit_stmt(stmt)
                continue
            visit_stmt(child)

    def visit_stmt(node: ast.AST) -> None:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        visit(node)

    visit(tree)
    return found


def _absolute(module: Module, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.package.split(".")
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_edges(modules: dict[str, Module]) -> dict[str, set[str]]:
    """Module -> the project modules it imports (``from p import m`` of a submodule ``m``
    counts as importing ``p.m``; the parent packages a dotted import loads do not count)."""
    edges: dict[str, set[str]] = {name: set() for name in modules}
    for name, module in modules.items():
        for node in runtime_imports(module.tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = _absolute(module, node)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                           for a in node.names]
            edges[name].update(t for t in targets if t in modules and t != name)
    return edges


def import_cycles(modules: dict[str, Module]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    edges = import_edges(modules)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                strongconnect(w)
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
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            strongconnect(v)
    return cycles


def long_modules(modules: dict[str, Module], limit: int = MAX_MODULE_LINES) -> dict[str, int]:
    """Modules over ``limit`` lines, with their line counts."""
    counts = {name: len(m.path.read_text().splitlines()) for name, m in modules.items()}
    return {name: n for name, n in counts.items() if n > limit}


def outcome_code_files(modules: dict[str, Module]) -> list[str]:
    """Modules that assign any outcome code at their top level."""
    out = []
    for name, module in modules.items():
        for node in module.tree.body:
            targets = node.targets if isinstance(node, ast.Assign) else \
                [node.target] if isinstance(node, ast.AnnAssign) else []
            if any(isinstance(t, ast.Name) and t.id in OUTCOME_CODES for t in targets):
                out.append(name)
                break
    return sorted(out)


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_imports(modules: dict[str, Module]) -> set[tuple[str, str, str]]:
    """``(importer, imported module, name)`` for every private name a module imports from,
    or reads as an attribute of, a project module of another package."""
    found = set()
    for name, module in modules.items():
        aliases: dict[str, str] = {}  # local name -> the project module it is bound to
        for node in runtime_imports(module.tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.asname and a.name in modules:
                        aliases[a.asname] = a.name
                continue
            base = _absolute(module, node)
            for a in node.names:
                sub = f"{base}.{a.name}"
                if sub in modules:
                    aliases[a.asname or a.name] = sub
                elif base in modules and _private(a.name) \
                        and modules[base].package != module.package:
                    found.add((name, base, a.name))
        for node in ast.walk(module.tree):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                    and node.value.id in aliases and _private(node.attr):
                target = aliases[node.value.id]
                if modules[target].package != module.package:
                    found.add((name, target, node.attr))
    return found


def top_level_modules(root: Path) -> list[str]:
    """The plain modules directly in the package folder ``root`` (its ``__init__.py`` too),
    not those of its subpackages."""
    return sorted(path.name for path in root.glob("*.py"))


# --- the checks on the package -------------------------------------------------------------
@pytest.fixture(scope="module")
def package() -> dict[str, Module]:
    return load_modules(PACKAGE_ROOT)


def test_no_import_cycles(package):
    assert import_cycles(package) == []


def test_no_module_over_the_line_limit(package):
    assert long_modules(package) == {}


def test_the_outcome_codes_are_defined_in_one_file(package):
    assert outcome_code_files(package) == ["ompl_terrain.vehicle.status"]


def test_few_plain_modules_at_the_top_level():
    loose = top_level_modules(PACKAGE_ROOT)
    assert len(loose) <= MAX_TOP_LEVEL_MODULES, loose


def test_no_private_name_crosses_a_package(package):
    found = private_imports(package)
    assert found - KNOWN_PRIVATE_IMPORTS == set()
    # An allow-listed offender that is gone must leave the list too.
    assert KNOWN_PRIVATE_IMPORTS - found == set()


# --- each detector finds what it is for ------------------------------------------------------
def _write(root: Path, files: dict[str, str]) -> dict[str, Module]:
    for rel, text in files.items():
        path = root / "pkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return load_modules(root / "pkg")


def test_the_cycle_detector_sees_function_level_imports_and_not_type_checking(tmp_path):
    modules = _write(tmp_path, {
        "__init__.py": "",
        "a.py": "def f():\n    from pkg import b\n",
        "b.py": "from pkg.a import f\n",
        "c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import d\n",
        "d.py": "import pkg.c\n",
    })
    assert import_cycles(modules) == [["pkg.a", "pkg.b"]]


def test_the_line_counter_finds_a_long_module(tmp_path):
    modules = _write(tmp_path, {"__init__.py": "", "long.py": "x = 1\n" * 8})
    assert long_modules(modules, limit=7) == {"pkg.long": 8}
    assert long_modules(modules, limit=8) == {}


def test_the_outcome_code_finder_finds_every_definition(tmp_path):
    modules = _write(tmp_path, {"__init__.py": "", "a.py": "OK = 0\nSTALL = 1\n",
                                "b.py": "from pkg.a import OK\n", "c.py": "STEP: int = 9\n"})
    assert outcome_code_files(modules) == ["pkg.a", "pkg.c"]


def test_the_private_name_finder_sees_imports_and_attributes(tmp_path):
    modules = _write(tmp_path, {
        "__init__.py": "", "x/__init__.py": "", "y/__init__.py": "",
        "x/m.py": "def _helper():\n    pass\n",
        "x/n.py": "from pkg.x.m import _helper\n",  # the same package: allowed
        "y/p.py": "from pkg.x.m import _helper\n",
        "y/q.py": "from pkg.x import m\nm._helper()\nm.__name__\n",
    })
    assert private_imports(modules) == {("pkg.y.p", "pkg.x.m", "_helper"),
                                        ("pkg.y.q", "pkg.x.m", "_helper")}


def test_the_top_level_counter_counts_plain_modules_only(tmp_path):
    modules = _write(tmp_path, {"__init__.py": "", "a.py": "", "b.py": "",
                                "sub/__init__.py": "", "sub/c.py": "", "sub/deep/d.py": ""})
    assert len(modules) == 6  # every file is a module of the package...
    # ...but only three are plain modules at its top level
    assert top_level_modules(tmp_path / "pkg") == ["__init__.py", "a.py", "b.py"]

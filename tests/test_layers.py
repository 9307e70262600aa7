"""Which package may import which (docs/extending.md, "Which package may import which"),
checked on the import graph of the installed package's sources: every ``import`` and
``from … import`` in every module, inside functions too, with relative imports resolved
and ``from package import module`` read as the module. A rule broken names the module,
the line and what it imported."""

from __future__ import annotations

import ast
import dataclasses
import functools
from pathlib import Path

import pytest
from package_layout import ROOT, package_folders

SOURCES = package_folders()  # where each installed package's sources are

# The floors, lowest first. A module may import its own unit, any unit of a lower floor,
# and (on a floor that is not `independent`) the other units of its floor.
FLOORS = (
    (
        "infrastructure",
        False,
        (
            "fireflyp",
            "fireflyp.readers",
            "fireflyp.paths",
            "fireflyp.tools",
            "fireflyp.provenance",
            "fireflyp.lock",
            "fireflyp.executors",
            "fireflyp.plotting",
            "fireflyp.verilog_equivalence",
        ),
    ),
    (
        "specification",
        False,
        ("fireflyp.config", "fireflyp.golden", "fireflyp.golden_torch", "fireflyp.cycles", "fireflyp.rule_schedule"),
    ),
    ("hardware", False, ("fireflyp.hdl",)),
    # the simulators and the synthesis flow both take the HDL; neither needs the other
    ("simulation and synthesis", True, ("fireflyp.cosim", "fireflyp.bitstream")),
    ("workloads", False, ("fireflyp.workloads",)),
    ("application", False, ("fireflyp.app", "fireflyp.cli")),
)


@dataclasses.dataclass(frozen=True)
class Import:
    module: str  # the importing module
    target: str  # the module (or package) it imports
    name: str | None  # the name taken from it (``from target import name``), else None
    line: int
    path: str


def module_name(root: Path, sources: dict, path: Path) -> str:
    for package, folder in sources.items():  # each package's folder is a top-level one of its own
        base = root / folder
        if path.is_relative_to(base):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            return ".".join([package, *parts])
    raise ValueError(f"{path}: not in any package's sources")


def imports(root: Path, sources: dict) -> list[Import]:
    found = []
    for folder in sources.values():
        for path in sorted((root / folder).rglob("*.py")):
            module = module_name(root, sources, path)
            package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                where = (
                    dict(module=module, line=node.lineno, path=str(path.relative_to(root)))
                    if isinstance(node, (ast.Import, ast.ImportFrom))
                    else None
                )
                if isinstance(node, ast.Import):
                    found += [
                        Import(target=a.name, name=None, **where)
                        for a in node.names
                        if a.name.split(".")[0] == "fireflyp"
                    ]
                elif isinstance(node, ast.ImportFrom):
                    if node.level:
                        base = package.split(".")[: len(package.split(".")) - node.level + 1]
                        target = ".".join(base + ([node.module] if node.module else []))
                    else:
                        target = node.module or ""
                    if target.split(".")[0] == "fireflyp":
                        found += [Import(target=target, name=a.name, **where) for a in node.names]
    return found


def unit_of(module: str) -> str:
    units = [u for _, _, floor in FLOORS for u in floor]
    return max((u for u in units if module == u or module.startswith(u + ".")), key=len)


def package_of(module: str) -> str:
    """The package a module belongs to: a unit that is a package of its own, else ``fireflyp``."""
    unit = unit_of(module)
    return unit if module != unit or unit in PACKAGE_UNITS else "fireflyp"


PACKAGE_UNITS = {
    "fireflyp.hdl",
    "fireflyp.cosim",
    "fireflyp.bitstream",
    "fireflyp.workloads",
    "fireflyp.app",
    "fireflyp.cli",
}


def floor_of(unit: str) -> int:
    return next(i for i, (_, _, units) in enumerate(FLOORS) if unit in units)


def imported(imp: Import, modules: set[str]) -> str:
    """The module an import takes: ``from package import module`` imports the module."""
    return f"{imp.target}.{imp.name}" if imp.name and f"{imp.target}.{imp.name}" in modules else imp.target


def violations(found: list[Import], modules: set[str]) -> list[str]:
    broken = []
    for imp in found:
        target = imported(imp, modules)
        mine, theirs = unit_of(imp.module), unit_of(target)
        if mine == theirs:
            continue
        where = f"{imp.path}:{imp.line}: {imp.module} imports {target}"
        mine_floor, their_floor = floor_of(mine), floor_of(theirs)
        if their_floor > mine_floor:
            broken.append(f"{where}: {FLOORS[mine_floor][0]} may not import {FLOORS[their_floor][0]}")
        elif their_floor == mine_floor and FLOORS[mine_floor][1]:
            broken.append(f"{where}: {mine} and {theirs} stand side by side on one floor and import neither")
        if (
            imp.name
            and imp.name.startswith("_")
            and not imp.name.startswith("__")
            and package_of(imp.module) != package_of(target)
        ):
            broken.append(f"{where}: the private name {imp.name} across packages")
    return broken


def _graph(root: Path, sources: dict):
    found = imports(root, sources)
    modules = {module_name(root, sources, p) for f in sources.values() for p in (root / f).rglob("*.py")}
    return found, modules


@functools.cache
def _package_graph():
    """The repository's own import graph, read once for the tests that look at it."""
    return _graph(ROOT, SOURCES)


def test_the_package_keeps_its_floors():
    found, modules = _package_graph()
    assert len(found) > 200  # the graph is really read
    assert {unit_of(m) for m in modules} == {u for _, _, floor in FLOORS for u in floor}, "a unit with no module"
    broken = violations(found, modules)
    assert broken == [], "\n".join(broken)


def test_no_import_circle_between_units():
    found, modules = _package_graph()
    edges = {}
    for imp in found:
        target = imported(imp, modules)
        if unit_of(imp.module) != unit_of(target):
            edges.setdefault(unit_of(imp.module), set()).add(unit_of(target))

    def reaches(start, goal, seen=()):
        return any(n == goal or (n not in seen and reaches(n, goal, (*seen, n))) for n in edges.get(start, ()))

    circles = sorted(u for u in edges if reaches(u, u))
    assert circles == [], f"units on an import circle: {circles}"


@pytest.mark.parametrize(
    "source, expected",
    [
        ("from fireflyp.cosim.backends import get_backend\n", "hardware may not import simulation and synthesis"),
        ("from ..app import report\n", "hardware may not import application"),
        ("from fireflyp.golden import _hidden\n", "the private name _hidden across packages"),
    ],
)
def test_a_forbidden_import_is_named(tmp_path, source, expected):
    """The checker on a copy of two units' sources with one forbidden import planted."""
    sources = {"fireflyp": "fireflyp", "fireflyp.hdl": "hdl", "fireflyp.cosim": "cosim"}
    for folder in ("fireflyp/app", "hdl", "cosim"):
        (tmp_path / folder).mkdir(parents=True)
        (tmp_path / folder / "__init__.py").write_text("")
    (tmp_path / "fireflyp" / "__init__.py").write_text("")
    (tmp_path / "fireflyp" / "golden.py").write_text("_hidden = 1\n")
    (tmp_path / "fireflyp" / "app" / "report.py").write_text("")
    (tmp_path / "cosim" / "backends.py").write_text("from fireflyp.hdl import design\n")  # allowed: down
    (tmp_path / "hdl" / "design.py").write_text("from fireflyp import config\n" + source)
    found, modules = _graph(tmp_path, sources)
    broken = violations(found, modules)
    assert len(broken) == 1 and expected in broken[0] and broken[0].startswith("hdl/design.py:2: "), broken

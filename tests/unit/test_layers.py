"""The parts of latcosim import one way: a part imports only itself and the layers below it.

Every ``.py`` under ``latcosim/`` is parsed (imports inside functions included, relative
imports resolved). An import of a higher layer, or of another part on the same layer
(``cosim`` and ``theory`` know nothing of each other), fails naming the file, the line and
the import. :data:`LAYERS` is the one statement of the order; README.md's map mirrors it
(a test checks that line). No SUMO.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

LAYERS = (
    {"foundation": ("latcosim.exceptions", "latcosim.ranges", "latcosim.kernels")},
    {"vehicle": ("latcosim.vehicle",)},
    {"road": ("latcosim.road",)},
    {"information": ("latcosim.information",)},
    {"controllers": ("latcosim.controllers",)},
    {"config": ("latcosim.config",)},
    {"results": ("latcosim.results",)},
    {"cosim": ("latcosim.cosim",), "theory": ("latcosim.theory",)},
    {"studies": ("latcosim.studies",)},
    {"api": ("latcosim", "latcosim.api", "latcosim.cli")},
)
"""Lowest first. ``latcosim`` itself is the public API (``latcosim/__init__.py``, lazy);
``from latcosim import __version__`` (its one plain value) is allowed from anywhere."""


def part_of(module: str) -> tuple[int, str] | None:
    """(layer, part) of a dotted module name of the package, or None if no part holds it."""
    best = None
    for level, parts in enumerate(LAYERS):
        for part, prefixes in parts.items():
            for prefix in prefixes:
                hit = module == prefix or (prefix != "latcosim"
                                           and module.startswith(prefix + "."))
                if hit and (best is None or len(prefix) > best[0]):
                    best = (len(prefix), level, part)
    return None if best is None else best[1:]


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted name -> file of every module and package under ``latcosim/``."""
    found = {}
    for file in sorted((root / "latcosim").rglob("*.py")):
        parts = list(file.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = file
    return found


def imports(module: str, source: str, known: set[str], package: bool = False):
    """(line, imported module) of every import of a latcosim module in ``source``."""
    here = module if package else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[:len(here.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                if target == "latcosim" and alias.name.startswith("__"):
                    continue  # __version__: a value, not the API
                name = f"{target}.{alias.name}"
                yield node.lineno, name if name in known else target


def violations(module: str, source: str, known: set[str], package: bool = False) -> list[str]:
    """The imports of ``source`` (module ``module``) that run against :data:`LAYERS`."""
    own = part_of(module)
    found = []
    for line, target in imports(module, source, known, package):
        if target.split(".")[0] != "latcosim":
            continue
        other = part_of(target)
        if other is None:
            found.append(f"line {line}: {target} is on no layer of LAYERS")
        elif other[1] != own[1] and other[0] >= own[0]:
            how = "on the same layer as" if other[0] == own[0] else "a layer above"
            found.append(f"line {line}: imports {target} ({other[1]}: {how} {own[1]})")
    return found


def test_every_module_is_on_a_layer():
    loose = [name for name in modules() if part_of(name) is None]
    assert not loose, f"modules on no layer of LAYERS (place them): {loose}"


def test_imports_run_one_way():
    found = modules()
    known = set(found)
    bad = []
    for name, file in found.items():
        for problem in violations(name, file.read_text(), known, file.name == "__init__.py"):
            bad.append(f"{file.relative_to(ROOT)} {problem}")
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


KNOWN = {"latcosim", "latcosim.cosim", "latcosim.cosim.sumo", "latcosim.cosim.loop",
         "latcosim.theory", "latcosim.theory.model", "latcosim.vehicle",
         "latcosim.vehicle.bicycle", "latcosim.vehicle.tyres", "latcosim.road.path",
         "latcosim.road", "latcosim.kernels"}


@pytest.mark.parametrize("module, source", [
    ("latcosim.vehicle.bicycle", "from latcosim.cosim.sumo import Simulation"),
    ("latcosim.vehicle.bicycle", "def f():\n    from latcosim.cosim import loop\n"),
    ("latcosim.vehicle.bicycle", "import latcosim.road.path"),
    ("latcosim.vehicle.bicycle", "from latcosim import cosim"),
    ("latcosim.vehicle.bicycle", "from latcosim import run"),
    ("latcosim.vehicle.bicycle", "from ..road import path"),
    ("latcosim.cosim.loop", "from latcosim.theory.model import closed_loop"),
    ("latcosim.kernels", "from latcosim.vehicle import bicycle"),
])
def test_an_upward_or_sideways_import_is_found(module, source):
    assert len(violations(module, source, KNOWN)) == 1


@pytest.mark.parametrize("module, source", [
    ("latcosim.vehicle.bicycle", "from latcosim import kernels\nfrom latcosim.vehicle import tyres"),
    ("latcosim.vehicle.bicycle", "from . import tyres\nfrom latcosim import __version__"),
    ("latcosim.cosim.loop", "import numpy as np\nfrom latcosim.road.path import DesiredPath"),
])
def test_a_downward_import_passes(module, source):
    assert violations(module, source, KNOWN) == []


def test_the_readme_map_names_the_same_order():
    line = " → ".join(" | ".join(f"`{p}`" for p in parts) for parts in reversed(LAYERS))
    assert line in (ROOT / "README.md").read_text(), (
        f"README.md's map should state the layer order of tests/unit/test_layers.py: {line}")

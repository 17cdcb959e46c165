"""The import rules of DESIGN.md section 2, checked on the source of every ptz3d module.

Every ``import`` and ``from ... import`` is read with :mod:`ast`, at module
level and inside functions (lazy imports count: they run too). Imports under
``if TYPE_CHECKING:`` never run, so they count for the layer order but not for
cycles. The rules:

* no import cycle;
* no ``from ptz3d.x import _private`` across modules;
* :mod:`ptz3d.errors` imports nothing from ptz3d;
* ``argparse`` only in :mod:`ptz3d.cli`;
* a lower layer never imports a higher one (:data:`LAYERS`).

docs/architecture.md describes the layout these rules keep.
"""

from __future__ import annotations

import ast
from pathlib import Path
from typing import NamedTuple

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "ptz3d"

# DESIGN.md section 2, from the bottom up; a module belongs to the first entry whose name
# is the module or a package above it. ``ptz3d`` itself (the package facade) has no layer.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # kernels: compiled inner loops on plain arrays (numba), with their numpy versions.
    ("base", ("ptz3d.errors", "ptz3d.defaults", "ptz3d.budget", "ptz3d.temporaries", "ptz3d.kernels")),
    # visibility is the line of sight from camera positions to grid cells: geometry, and the Site holds its cache.
    ("geometry", ("ptz3d.camera", "ptz3d.scene", "ptz3d.mesh", "ptz3d.raycast", "ptz3d.grid", "ptz3d.terrain",
                  "ptz3d.visibility")),
    # geo: geodata in (OSM, GeoJSON footprints) and the GIS files out, the files layer of DESIGN.md.
    ("files", ("ptz3d.files", "ptz3d.geo")),
    ("site", ("ptz3d.site",)),
    ("model", ("ptz3d.coverage", "ptz3d.quality", "ptz3d.pedestrians", "ptz3d.metrics", "ptz3d.alul", "ptz3d.reachable",
               "ptz3d.occlusion", "ptz3d.dori", "ptz3d.requirements")),
    ("control", ("ptz3d.control",)),
    # built on the controllers: tiling (solve by tiles); mounts (candidate camera places); placement and tours later.
    ("design", ("ptz3d.tiling", "ptz3d.mounts", "ptz3d.placement", "ptz3d.patrol")),
    ("sim", ("ptz3d.sim",)),
    ("render", ("ptz3d.render",)),
    ("outputs", ("ptz3d.viz", "ptz3d.animation", "ptz3d.report", "ptz3d.export", "ptz3d.gis")),
    # procedural writes sample scenes (and renders their panoramas), draft the draft scene of a mesh; bench times
    # everything; fuzzing runs the CLI on hostile files.
    ("apps", ("ptz3d.experiments", "ptz3d.serve", "ptz3d.cli", "ptz3d.procedural", "ptz3d.draft", "ptz3d.bench",
              "ptz3d.fuzzing")),
)

# Imports that break the layer order today, each with the reason and who removes it.
# Keep this list short and explicit; an entry that no longer matches fails the test.
KNOWN_LAYER_EXCEPTIONS: dict[tuple[str, str], str] = {}
# Private names imported across modules today, (importer, module, name) -> reason; none now.
KNOWN_PRIVATE_IMPORTS: dict[tuple[str, str, str], str] = {}


class Import(NamedTuple):
    importer: str  # the module that imports
    module: str  # the ptz3d module it imports (or takes a name from)
    names: tuple[str, ...]  # the names of ``from module import names`` (empty for ``import module``)
    line: int
    type_only: bool  # under ``if TYPE_CHECKING:``

    def __str__(self) -> str:
        what = f"from {self.module} import {', '.join(self.names)}" if self.names else f"import {self.module}"
        return f"{self.importer} (line {self.line}): {what}"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES: dict[str, Path] = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports_of(name: str, path: Path) -> list[Import]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    type_only_nodes = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If) and _is_type_checking(block)
                       for stmt in block.body for n in ast.walk(stmt)}
    found = []
    for node in ast.walk(tree):
        type_only = id(node) in type_only_nodes
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "ptz3d" or alias.name.startswith("ptz3d."):
                    found.append(Import(name, alias.name, (), node.lineno, type_only))
                elif alias.name == "argparse":
                    found.append(Import(name, "argparse", (), node.lineno, type_only))
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == "argparse":
                found.append(Import(name, "argparse", tuple(a.name for a in node.names), node.lineno, type_only))
            if not (target == "ptz3d" or target.startswith("ptz3d.")):
                continue
            names = tuple(a.name for a in node.names)
            submodules = [n for n in names if f"{target}.{n}" in MODULES]
            # ``from ptz3d.x import y`` with y a module imports ptz3d.x.y; other names come from ptz3d.x itself.
            for sub in submodules:
                found.append(Import(name, f"{target}.{sub}", (), node.lineno, type_only))
            rest = tuple(n for n in names if n not in submodules)
            if rest:
                found.append(Import(name, target, rest, node.lineno, type_only))
    return found


IMPORTS: list[Import] = [imp for name, path in MODULES.items() for imp in _imports_of(name, path)]


def layer_of(module: str) -> int | None:
    for rank, (_, prefixes) in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank
    return None


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as ``[a, b, ..., a]``, or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    for root in sorted(edges):
        if state.get(root):
            continue
        path, stack = [root], [iter(sorted(edges[root]))]
        state[root] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(edges.get(nxt, ()))))
    return None


# --------------------------------------------------------------------------
# the rules
# --------------------------------------------------------------------------

def test_every_import_is_read():
    assert "ptz3d.errors" in MODULES and "ptz3d.cli" in MODULES and "ptz3d.files.scene_file" in MODULES
    assert any(i.importer == "ptz3d.cli.common" and i.module == "ptz3d.files.results" for i in IMPORTS)  # a lazy import


def test_no_import_cycle():
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for imp in IMPORTS:
        if imp.module in MODULES and imp.module != imp.importer and not imp.type_only:
            edges[imp.importer].add(imp.module)
    cycle = find_cycle(edges)
    if cycle:
        lines = [str(next(i for i in IMPORTS if i.importer == a and i.module == b and not i.type_only))
                 for a, b in zip(cycle, cycle[1:])]
        pytest.fail("import cycle " + " -> ".join(cycle) + ":\n  " + "\n  ".join(lines))


def test_no_private_name_imported_from_another_module():
    bad = [f"{imp} takes {n}" for imp in IMPORTS if imp.module != "argparse" and imp.module != imp.importer
           for n in imp.names if n.startswith("_") and not n.startswith("__")
           and (imp.importer, imp.module, n) not in KNOWN_PRIVATE_IMPORTS]
    assert not bad, "private names imported across modules; make them public or move them beside their user:\n  " + "\n  ".join(bad)


def test_known_private_imports_still_exist():
    found = {(i.importer, i.module, n) for i in IMPORTS for n in i.names}
    stale = [k for k in KNOWN_PRIVATE_IMPORTS if k not in found]
    assert not stale, f"remove these from KNOWN_PRIVATE_IMPORTS, they are gone: {stale}"


def test_errors_imports_nothing_from_ptz3d():
    bad = [str(i) for i in IMPORTS if i.importer == "ptz3d.errors" and i.module != "argparse"]
    assert not bad, "ptz3d.errors is the bottom of the import graph:\n  " + "\n  ".join(bad)


def test_argparse_only_in_the_cli():
    bad = [str(i) for i in IMPORTS if i.module == "argparse" and not (i.importer == "ptz3d.cli" or i.importer.startswith("ptz3d.cli."))]
    assert not bad, "argparse outside ptz3d/cli (experiments and libraries take plain arguments):\n  " + "\n  ".join(bad)


def test_every_module_has_a_layer():
    missing = [m for m in MODULES if m != "ptz3d" and layer_of(m) is None]
    assert not missing, f"add these modules to a layer of LAYERS (DESIGN.md section 2): {missing}"


def test_lower_layers_never_import_higher_ones():
    bad = []
    for imp in IMPORTS:
        low, high = layer_of(imp.importer), layer_of(imp.module)
        if low is None or high is None or high <= low or (imp.importer, imp.module) in KNOWN_LAYER_EXCEPTIONS:
            continue
        bad.append(f"{imp}  [{LAYERS[low][0]} imports {LAYERS[high][0]}]")
    assert not bad, "a lower layer imports a higher one (DESIGN.md section 2):\n  " + "\n  ".join(bad)


def test_known_layer_exceptions_still_exist():
    found = {(i.importer, i.module) for i in IMPORTS}
    stale = [k for k in KNOWN_LAYER_EXCEPTIONS if k not in found]
    assert not stale, f"remove these from KNOWN_LAYER_EXCEPTIONS, they are gone: {stale}"


def test_find_cycle_names_the_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_every_public_name_of_the_package_resolves():
    """``ptz3d.X`` for each name of ``ptz3d.__all__`` (imported lazily, so a moved name would fail only when used)."""
    import ptz3d

    for name in ptz3d.__all__:
        assert getattr(ptz3d, name) is not None, name

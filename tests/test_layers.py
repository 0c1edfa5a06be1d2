"""The package's layering, checked on the source: imports point one way, privacy is kept.

Layers, lowest first: ``kernels``, ``methods`` and ``errors`` (import nothing of
hepsmooth's above them), ``elements``, ``mesh``, ``io``, ``report`` (pictures and reports), then
``cli`` and ``testing`` on top.
A module may import its own layer and the layers below; a leading underscore is
private to its subpackage.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hepsmooth"
RANK = {
    "kernels": 0,
    "methods": 0,
    "errors": 0,
    "elements": 1,
    "mesh": 2,
    "io": 3,
    "report": 4,
    "dask": 4,
    "cli": 5,
    "testing": 5,
}
TOP = max(RANK.values())


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _layer(dotted: str) -> str | None:
    """``hepsmooth.mesh.model`` -> ``mesh``; ``hepsmooth`` itself -> None."""
    parts = dotted.split(".")
    if len(parts) < 2 or parts[0] != "hepsmooth" or parts[1] in ("__init__", "__main__"):
        return None
    return parts[1]


def _imports(path: Path) -> list[tuple[str, list[str], int]]:
    """``(absolute module, imported names, line)`` of every hepsmooth import in ``path``."""
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    package = list(rel.parts[:-1])
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *(node.module.split(".") if node.module else [])])
            out.append((module, [a.name for a in node.names], node.lineno))
        elif isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names]
    return [(m, names, line) for m, names, line in out if m.split(".")[0] == "hepsmooth"]


def _own(path: Path) -> str:
    return ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    own = _layer(_own(path))
    if own is None:  # hepsmooth/__init__.py and __main__.py re-export from every layer
        return
    for module, _, line in _imports(path):
        target = _layer(module)
        if target is None:  # "import hepsmooth": the public API, for the layers on top
            assert RANK[own] == TOP, f"{path.name}:{line} imports the hepsmooth root"
            continue
        if target == "data":
            continue
        assert RANK[target] <= RANK[own], f"{own} imports {module} ({path.name}:{line})"
        if own == "kernels":
            assert target == "kernels", f"kernels import {module} ({path.name}:{line})"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_private_name_crosses_a_subpackage(path):
    own = _layer(_own(path))
    for module, names, line in _imports(path):
        if _layer(module) == own:
            continue
        private_module = [p for p in module.split(".") if p.startswith("_") and p != "__init__"]
        private_names = [n for n in names if n.startswith("_") and n != "__version__"]
        assert not private_module and not private_names, f"{path.name}:{line}: {module} {names}"


def test_the_checker_sees_relative_imports():
    """A guard for the two tests above: they must resolve ``from ..x import y``."""
    found = {m for m, _, _ in _imports(PACKAGE / "mesh" / "smoothing.py")}
    assert "hepsmooth.elements.cells" in found and "hepsmooth.mesh.loops" in found
    kernels = {m for p in (PACKAGE / "kernels").rglob("*.py") for m, _, _ in _imports(p)}
    assert kernels and all(m.startswith("hepsmooth.kernels") for m in kernels)


def _private_definitions(path: Path) -> set[str]:
    """Private names a module defines: functions, classes, attributes set on ``self``."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            out.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            out.add(node.id)
    return {n for n in out if n.startswith("_") and not n.startswith("__")}


def _private_uses(path: Path) -> list[tuple[str, int]]:
    """``obj._name`` read in ``path`` on anything but ``self``/``cls``."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.Attribute) or not node.attr.startswith("_"):
            continue
        if node.attr.startswith("__") or (
            isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")
        ):
            continue
        out.append((node.attr, node.lineno))
    return out


#: Public API that starts with an underscore (named tuples').
_NAMEDTUPLE_API = {"_fields", "_replace", "_asdict", "_make", "_field_defaults"}


@functools.cache
def _private_by_layer() -> dict[str | None, set[str]]:
    out: dict[str | None, set[str]] = {}
    for p in _modules():
        out.setdefault(_layer(_own(p)), set()).update(_private_definitions(p))
    return out


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_private_attribute_crosses_a_layer(path):
    """``state._buffers()`` from another layer reaches into an object's internals: a private
    attribute defined only in other layers of hepsmooth may not be used here."""
    own = _layer(_own(path))
    layers = _private_by_layer()
    mine = layers.get(own, set())
    others = set().union(*(names for layer, names in layers.items() if layer != own))
    for name, line in _private_uses(path):
        if name in _NAMEDTUPLE_API:
            continue
        assert not (name in others and name not in mine), f"{path.name}:{line}: .{name}"


def _module_of(path: Path) -> str:
    """``hepsmooth/io/vtk.py`` -> ``hepsmooth.io.vtk``; a package's ``__init__`` is the package."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    """Module -> the hepsmooth modules it imports, at the top or inside a function (a lazy
    import closes a circle as well). ``from pkg import sub`` is an edge to ``pkg.sub`` when
    that is a module; the parent packages Python imports along the way are no edges."""
    modules = {_module_of(p): p for p in _modules()}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for own, path in modules.items():
        for module, names, _ in _imports(path):
            for target in [f"{module}.{n}" for n in names if f"{module}.{n}" in modules] or [
                module
            ]:
                while target not in modules and "." in target:
                    target = target.rsplit(".", 1)[0]
                if target in modules and target != own:
                    graph[own].add(target)
    return graph


def test_the_import_graph_has_no_cycles():
    """No module imports itself through others (issue 23: the io registry and the format
    modules did, over ``WriteOptions``)."""
    graph = _import_graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    cycles = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cycles.append(" -> ".join([*path[path.index(t) :], t]))
            elif t not in state:
                visit(t, [*path, t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)
    assert "hepsmooth.io.vtk" in graph["hepsmooth.io.registry"]  # the checker sees lazy imports

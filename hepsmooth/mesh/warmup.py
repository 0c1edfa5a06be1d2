"""Compile every kernel once so that later runs load them from numba's cache.

numba compiles a kernel on its first call and caches it on disk (``cache=True``), so the
first ``hepsmooth smooth`` on a machine pays the compilation (tens of seconds on 2 cores)
and every later one loads the kernels in about a second. :func:`warm_up` makes that first
call on tiny inputs, so that an install step (``hepsmooth warmup``) pays it instead of the
user's first job: the mesh passes of every method, in float64 and float32, on the sample's
cell types, on tet-only and hex-only meshes, on a mesh of every table type (what every
mesh of three or more types runs) with and without a general polyhedron, the untangling
passes of those meshes (float64), Verdict's metrics (float64), and the element kernels in
float64 and float32. The passes that visit cells of any type are compiled for the types of
a one- or two-type mesh (``mesh.arrays.EXACT_TYPES``): another such mix still compiles
those (a few seconds) on its first run. :func:`watch_compiles` tells when a run compiles
instead of loading.
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Callable

import numpy as np

from ..elements.cells import CELL_TYPES, TYPE_NAMES
from .model import CellBlock, Mesh

#: Cell types whose single-type meshes are warmed up too (the most common meshes).
WARM_SINGLE = ("tetra", "hexahedron")


def _every_type() -> Mesh:
    """One ideal cell of every table type, side by side, plus a cube as a polyhedron."""
    from .polyfaces import PolyFaces

    points, blocks, offset = [], [], 0
    for i, name in enumerate(TYPE_NAMES):
        X = CELL_TYPES[name].ideal(1.0) + np.array([3.0 * i, 0.0, 0.0])
        points.append(X)
        blocks.append(CellBlock(name, np.arange(len(X))[None] + offset))
        offset += len(X)
    cube = CELL_TYPES["hexahedron"].ideal(1.0) + np.array([-3.0, 0.0, 0.0])
    top = ((4, 5, 6), (4, 6, 7))  # the top split in two: no table type, a general polyhedron
    faces = [f for f in CELL_TYPES["hexahedron"].faces if set(f) != {4, 5, 6, 7}] + list(top)
    points.append(cube)
    pf = PolyFaces.from_lists([[np.add(f, offset) for f in faces]])
    blocks.append(CellBlock("polyhedron8", np.arange(8)[None] + offset, pf))
    return Mesh(np.vstack(points), blocks)


def _polygon_meshes() -> dict[str, Mesh]:
    """A planar plate (quads, triangles and a pentagon fan, distorted) and a closed surface
    (a cube's faces in 4 × 4 quads each projected onto the unit sphere, half of them split
    into triangles): the polygon runs' passes and the sliding projection."""
    n = 4
    x, y = np.meshgrid(np.linspace(0.0, 1.0, n + 1), np.linspace(0.0, 1.0, n + 1))
    grid = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.stack([i[:-1, :-1], i[:-1, 1:], i[1:, 1:], i[1:, :-1]], -1).reshape(-1, 4)
    plate = grid.copy()
    plate[i[1:-1, 1:-1].ravel(), :2] += 0.05  # inner nodes moved: the runs have work to do
    pentagon = np.array([[2.0 + np.cos(a), np.sin(a), 0.0] for a in np.arange(5) * 0.4 * np.pi])
    planar = Mesh(np.vstack([plate, pentagon]), [
        CellBlock("quad", quads[: len(quads) // 2]),
        CellBlock("triangle", np.concatenate([quads[len(quads) // 2 :, :3],
                                              quads[len(quads) // 2 :, [0, 2, 3]]])),
        CellBlock("polygon", np.arange(5)[None] + len(plate)),
    ])  # fmt: skip
    faces, points = [], []
    for axis in range(3):
        for side in (-1.0, 1.0):
            u, v = [a for a in range(3) if a != axis]
            P = np.zeros((len(grid), 3))
            P[:, axis] = side
            P[:, u], P[:, v] = 2.0 * grid[:, 0] - 1.0, 2.0 * grid[:, 1] - 1.0
            f = quads if side * (1 if axis != 1 else -1) > 0 else quads[:, ::-1]
            faces.append(f + sum(len(p) for p in points))
            points.append(P)
    X = np.vstack(points)
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    X, inverse = np.unique(np.round(X, 12), axis=0, return_inverse=True)
    F = inverse.ravel()[np.concatenate(faces)]
    half = len(F) // 2
    tris = np.concatenate([F[half:, :3], F[half:, [0, 2, 3]]])
    sphere = Mesh(X, [CellBlock("quad", F[:half]), CellBlock("triangle", tris)])
    return {"planar polygons": planar, "surface polygons": sphere}


def _untangle_kernels(mesh: Mesh) -> None:
    """The untangling passes of ``mesh``'s cell types (float64), compiled by a call on no
    node: a tangled mesh of those types then only loads them."""
    from . import passes
    from .arrays import mesh_arrays

    A = mesh_arrays(mesh)
    kernels = passes.untangle_passes(A)
    P = np.ascontiguousarray(mesh.points, dtype=np.float64)
    none = np.zeros(0, dtype=np.int64)
    kernels.sweeps(P, np.ones(len(P), dtype=np.bool_), none, A.topo, A.neighbours, 0.1, 1)
    kernels.cell_energy(P, A.topo, 0.1, np.empty(A.num_cells))


def warm_up(report: Callable[[str, float], None] | None = None) -> float:
    """Compile (or load) every kernel; returns the seconds it took. ``report(step, s)`` is
    told each step as it finishes."""
    import hepsmooth.elements as el

    from ..kernels.metrics.verdict import METRICS as VERDICT_METRICS
    from ..methods import MESH_METHODS, METHODS, TRANSFORMATIONS
    from .generate import honeycomb
    from .metrics import cell_metrics
    from .quality import cell_quality
    from .smoothing import smooth_mesh

    t0 = time.perf_counter()

    def step(name: str, fn: Callable[[], object]) -> None:
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fn()
        if report is not None:
            report(name, time.perf_counter() - start)

    sample = honeycomb(2, 2, 1, distort=0.2)
    mixed = _every_type()
    single = {b.type: Mesh(mixed.points, [b]) for b in mixed.blocks if b.type in WARM_SINGLE}

    def short(method: str) -> dict:  # a short run: only the limits the method's phases take
        return {"max_steps": 50} if "sequential" in METHODS[method].phases else {}

    for dtype in (np.float64, np.float32):
        mesh = sample.with_points(sample.points.astype(dtype))
        for method in MESH_METHODS:
            step(f"mesh: {method} ({np.dtype(dtype).name})",
                 lambda m=method, mesh=mesh: smooth_mesh(mesh, m, **short(m)))  # fmt: skip
    tables = Mesh(mixed.points, [b for b in mixed.blocks if b.type in CELL_TYPES])
    free = {f"{name} only": mesh for name, mesh in single.items()}
    free.update({"every table type": tables, "every cell type": mixed})
    for name, mesh in free.items():
        step(f"mesh: {name}", lambda mesh=mesh: [smooth_mesh(mesh, m, boundary="free",
                                                             **short(m))
                                                 for m in MESH_METHODS])  # fmt: skip
    for name, mesh in _polygon_meshes().items():
        for dtype in (np.float64, np.float32):
            typed = mesh.with_points(mesh.points.astype(dtype))
            runs = [(method, short(method)) for method in MESH_METHODS]
            step(f"mesh: {name} ({np.dtype(dtype).name})",
                 lambda t=typed, r=runs: [smooth_mesh(t, m, **k) for m, k in r])  # fmt: skip
    for name, mesh in {"sample": sample, **free}.items():
        step(f"untangling: {name}", lambda mesh=mesh: _untangle_kernels(mesh))
    step("mesh: quality", lambda: cell_quality(mixed))
    step("mesh: Verdict metrics", lambda: cell_metrics(mixed, VERDICT_METRICS))
    for dtype in (np.float64, np.float32):
        H = el.regular_pyramid() + 0.1 * np.random.default_rng(0).standard_normal((64, 7, 3))
        H = H.astype(dtype)
        step(f"elements ({np.dtype(dtype).name})", lambda H=H: (
            [el.transform(H, m) for m in TRANSFORMATIONS], el.smooth(H), el.energy(H),
            el.mean_ratio(H), el.regularity(H), el.valid(H)))  # fmt: skip
    return time.perf_counter() - t0


def watch_compiles(
    on_start: Callable[[], None], on_end: Callable[[], None] | None = None
) -> Callable[[], None]:
    """Call ``on_start()`` each time numba starts compiling a kernel and ``on_end()`` when
    it is done, until the returned function is called (it stops the watch).

    A compilation is a cache miss: the first run on a machine, or a mesh with a new mix
    of cell types (17 s for an all-hex mesh after the sample's kernels were cached); a
    kernel loaded from numba's cache (about a second for a whole job) calls neither.
    Whether a cache file exists says nothing about the cell-type mix at hand, so numba's
    own ``numba:compile`` event decides. An exception ``on_start`` raises is raised inside
    numba's compiler (``hepsmooth`` uses that as a safe point for a signal).
    """
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, event) -> None:
            on_start()

        def on_end(self, event) -> None:
            if on_end is not None:
                on_end()

    listener = Listener()
    event.register("numba:compile", listener)
    return functools.partial(event.unregister, "numba:compile", listener)

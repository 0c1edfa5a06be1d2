"""Planar polygon meshes and 3-D surface meshes side by side (issue 28).

The same meshes go through every tool in one run, each output measured by the same code:

* **planar** (z = 0, the boundary held): gmsh's plate with three holes
  (``hepsmooth.testing.gmsh_meshes.plate_with_holes_2d``) in triangles, quads and both,
  its interior nodes jittered by up to :data:`JITTER` × their shortest edge, and in quads
  with a few cells folded over (``tangle``); Mesquite's randomized 10 × 10 quad square
  rebuilt (``random_quad_square``); and, when a folder holding Mesquite's ``meshFiles`` is
  given (``--mesquite-meshes DIR`` or ``MESQUITE_MESHES``; searched recursively), its own
  2-D files :data:`MESQUITE_2D` (``meshFiles/2D/vtk``: the randomized square, Shashkov's
  4 096-quad and 8 192-triangle meshes, two tangled quad meshes).
  Peers: gmsh's 2-D optimizers ``Laplace2D`` and ``Relocate2D`` run in the builder's own
  model (the CAD plate: ``gmsh_meshes.gmsh_optimized``), and Mesquite's published results
  on its files (:data:`MESQUITE_PUBLISHED`).
* **surfaces** (nodes sliding within the input surface): ``surface_mesh`` of an OCC sphere,
  torus and CAD part (a box with filleted vertical edges and a through hole), triangles,
  and the part in quads, every node inside a CAD face jittered by up to :data:`JITTER`
  (quads: :data:`QUAD_SURFACE_JITTER`) ×
  its shortest edge within the exact surface (``gmsh.model.getClosestPoint``). Peers:
  pyvista's ``PolyData.smooth`` (Laplacian, ``vtkSmoothPolyDataFilter``) at ``n_iter=100``
  (pyvista's "Surface Smoothing" example: "Smooth the surface even more") and its
  ``smooth_taubin`` (``vtkWindowedSincPolyDataFilter``) at its documented defaults
  (``n_iter=20, pass_band=0.1``); gmsh's ``Laplace2D`` and ``Relocate2D`` on the CAD model.

hepsmooth (:func:`run_hepsmooth`): ``getme``, ``getme-simultaneous`` and ``laplace``,
``boundary="hold"`` on the planar meshes (and ``"slide"`` as a second row), ``"slide"`` on
the surfaces; until ``smooth_mesh`` takes polygon cells it prints "hepsmooth: not available
yet" and the peers run alone.

Measures: VTK's ``vtkMeshQuality`` triangle / quad **shape** (1 ideal, 0 degenerate) min
and mean over all cells; **invalid** cells (planar: a corner area of the wrong sign, the
input's orientation; surfaces: a corner normal against the input cell's normal); Mesquite's
inverse mean ratio (IMR, planar; :func:`imr_2d`) avg/max where Mesquite published it; the
largest distance of an output node from the input's facets (trimesh
``proximity.closest_point``) over the bounding-box diagonal, and from the exact CAD surface
(:func:`hepsmooth.testing.gmsh_meshes.cad_distance`); the enclosed volume's change; the
largest distance of an input feature node (dihedral angle > :data:`FEATURE_ANGLE`) from
the input's feature edges; planar: that of a boundary node from the input boundary::

    python benchmarks/surfaces.py [--quick] [--mesquite-meshes DIR] [--update-docs]

Also a section of ``compare.py`` (``--sections surfaces``). ``--update-docs`` writes the
section into ``docs/benchmarks.md`` (replacing an older one).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import peers
import workloads
from sections import Section, emit, fmt, table

import hepsmooth as hs
from hepsmooth.testing import gmsh_meshes as gm

ROOT = Path(__file__).resolve().parent.parent
TITLE = "Planar polygons and surface meshes (issue 28)"
#: Interior nodes move by up to this × their shortest edge (planar and surface inputs).
JITTER = 0.3
SEED = 1
#: The surface quads' jitter (0.25 leaves a non-convex quad on the coarse part).
QUAD_SURFACE_JITTER = 0.2
FEATURE_ANGLE = 30.0  # degrees, hepsmooth's default
#: ``(label, generator, params, quick params)`` of the planar gmsh meshes.
PLANAR_CASES = (
    ("plate, triangles, jittered", "plate_with_holes_2d",
     {"kind": "triangle", "h": 0.03, "jitter": JITTER, "seed": SEED}, {"h": 0.2}),
    ("plate, quads, jittered", "plate_with_holes_2d",
     {"kind": "quad", "h": 0.03, "jitter": JITTER, "seed": SEED}, {"h": 0.2}),
    ("plate, mixed, jittered", "plate_with_holes_2d",
     {"kind": "mixed", "h": 0.03, "jitter": JITTER, "seed": SEED}, {"h": 0.2}),
    ("plate, quads, tangled", "plate_with_holes_2d",
     {"kind": "quad", "h": 0.05, "tangle": 6, "seed": SEED}, {"h": 0.15, "tangle": 2}),
    ("random 10 × 10 quad square", "random_quad_square", {"n": 10, "seed": SEED}, {}),
)  # fmt: skip
#: ``(label, shape, params, quick params)`` of the surface meshes.
SURFACE_CASES = (
    ("sphere, triangles", "sphere", {"h": 0.05, "jitter": JITTER, "seed": SEED}, {"h": 0.3}),
    ("torus, triangles", "torus", {"h": 0.04, "jitter": JITTER, "seed": SEED}, {"h": 0.3}),
    ("CAD part, triangles", "part", {"h": 0.04, "jitter": JITTER, "seed": SEED}, {"h": 0.2}),
    # quads: jitter 0.25 leaves a non-convex quad (h = 0.2, seed 1); at h = 0.2 gmsh's quads
    # hold a near-flat corner on the hole's wall that smooth_mesh refuses (all nodes held)
    ("CAD part, quads", "part", {"h": 0.04, "jitter": QUAD_SURFACE_JITTER, "seed": SEED,
                                 "quads": True}, {"h": 0.15}),
)  # fmt: skip
#: Mesquite's public 2-D meshes (``meshFiles/2D/vtk``) this section runs when given.
MESQUITE_2D = ("square_quad_10_rand.vtk", "shashkov_quad.vtk", "shashkov.vtk",
               "tangled_horse1.vtk", "shest_grid32.vtk")  # fmt: skip
#: Mesquite's own results on its files, from trilinos/mesquite (ea2fc2a7)
#: ``testSuite/benchmark_tests/benchmark_tests_results.txt`` (Mesquite 2.2.0, its
#: QualityAssessor over the free elements, IMR = inverse mean ratio) and
#: ``doc/user/examples.tex`` (the tutorial's ``wrapper`` on the randomized square):
#: ``{file: [(wrapper, input IMR (min, avg, max), output IMR (min, avg, max), inverted in,
#: inverted out, seconds)]}``.
MESQUITE_PUBLISHED = {
    "square_quad_10_rand.vtk": [
        ("LaplaceWrapper", (1.01013, 1.16655, 1.79134), (1.0, 1.0, 1.00001), 0, 0, 0.01),
    ],
    "shashkov_quad.vtk": [
        ("LaplaceWrapper, term. crit. 0.001", (1.00359, 11.4156, 140.513),
         (1.03284, 4.11566, 31.5808), 0, 0, 0.78),
        ("LaplaceWrapper, vertex movement limit 0.1", (1.00359, 11.4156, 140.513),
         (1.03414, 4.11516, 30.545), 0, 0, 0.75),
    ],
    "tangled_horse1.vtk": [("UntangleWrapper BETA", None, None, 12, 0, 0.01),
                           ("UntangleWrapper SIZE", None, None, 12, 0, 0.03),
                           ("UntangleWrapper SHAPESIZE", None, None, 12, 0, 0.02)],
    "shest_grid32.vtk": [("UntangleWrapper BETA, term. crit. 0.005", None, None, 9, 0, 0.03),
                         ("UntangleWrapper SIZE, term. crit. 0.005", None, None, 9, 0, 0.45),
                         ("UntangleWrapper SHAPESIZE", None, None, 9, 0, 0.27)],
}  # fmt: skip
MESQUITE_SOURCE = (
    "trilinos/mesquite ea2fc2a7, `testSuite/benchmark_tests/benchmark_tests_results.txt` "
    "(Mesquite 2.2.0; the randomized square's also in `doc/user/examples.tex`)"
)
#: gmsh's 2-D optimizers and their iteration counts (``optimize(method, niter=...)``).
GMSH_METHODS = (("Laplace2D", 1), ("Laplace2D", 10), ("Relocate2D", 1), ("Relocate2D", 10))
#: pyvista's smoothers: ``(label, method, options)``. ``smooth``: ``n_iter=100`` and 1000
#: (pyvista's Surface Smoothing example: "Smooth the surface even more", then "a crazy high
#: value. Note how this causes the mesh to shrink"); ``smooth_taubin``: its defaults.
PYVISTA = (
    ("pyvista smooth(n_iter=100)", "smooth", {"n_iter": 100}),
    ("pyvista smooth(n_iter=1000)", "smooth", {"n_iter": 1000}),
    ("pyvista smooth_taubin(n_iter=20, pass_band=0.1)", "smooth_taubin",
     {"n_iter": 20, "pass_band": 0.1}),
)  # fmt: skip
#: On the planar meshes: ``smooth`` with the boundary held (``boundary_smoothing=False``:
#: VTK's ``vtkSmoothPolyDataFilter`` then keeps boundary vertices), a plain relaxed
#: Laplacian in the plane.
PYVISTA_PLANAR = (
    ("pyvista smooth(n_iter=100, boundary_smoothing=False)", "smooth",
     {"n_iter": 100, "boundary_smoothing": False}),
    ("pyvista smooth(n_iter=1000, boundary_smoothing=False)", "smooth",
     {"n_iter": 1000, "boundary_smoothing": False}),
)  # fmt: skip
HEPSMOOTH_METHODS = ("getme", "getme-simultaneous", "laplace", "laplace-plain")
#: The curved sliding surface through the input's nodes (a surface mesh's default, ``auto``,
#: slides on the input's facets).
SMOOTH = {"slide_surface": "smooth"}
WARM = {"getme": {"max_iter": 1, "max_steps": 1}, "getme-simultaneous": {"max_iter": 1},
        "laplace": {"max_iter": 1}, "laplace-plain": {"max_iter": 1}}  # fmt: skip


# -- the input: points and polygon blocks ------------------------------------------------------


@dataclass
class Case:
    """One input mesh and every tool's row on it."""

    name: str
    kind: str  # "planar" or "surface"
    mesh: hs.Mesh
    shape: str | None = None  # the CAD shape of a surface (for the exact distance)
    generator: tuple[str, dict[str, Any]] | None = None  # a gmsh builder (gmsh peers)
    published: list[tuple] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def cells(self) -> int:
        return sum(len(c) for _, c in polygon_blocks(self.mesh))

    @property
    def types(self) -> str:
        counts: dict[str, int] = {}
        for t, c in polygon_blocks(self.mesh):
            counts[t] = counts.get(t, 0) + len(c)
        return " + ".join(f"{n} {t}" for t, n in counts.items())


def polygon_blocks(mesh: hs.Mesh) -> list[tuple[str, np.ndarray]]:
    """The triangle and quad cells, one ``(type, cells)`` per type (blocks merged)."""
    out = []
    for t in ("triangle", "quad"):
        blocks = [b.cells for b in mesh.blocks if b.type == t]
        if blocks:
            out.append((t, np.concatenate(blocks)))
    return out


def find_mesquite_files(folder: Path | None) -> dict[str, Path]:
    """``{name: path}`` of :data:`MESQUITE_2D` under ``folder`` (recursively)."""
    if folder is None or not folder.is_dir():
        return {}
    found = {}
    for name in MESQUITE_2D:
        hits = sorted(folder.rglob(name))
        if hits:
            found[name] = hits[0]
    return found


def read_polygons(path: Path) -> hs.Mesh:
    """A Mesquite legacy VTK file as a :class:`hs.Mesh` of its triangles and quads only."""
    mesh = hs.read(path)
    blocks = [hs.CellBlock(t, c) for t, c in polygon_blocks(mesh)]
    return hs.Mesh(mesh.points, blocks, point_data=dict(mesh.point_data))


# -- measures ----------------------------------------------------------------------------------


def diagonal(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.ptp(points, axis=0)))


def vtk_shape(points: np.ndarray, blocks: list[tuple[str, np.ndarray]]) -> np.ndarray:
    """VTK's ``vtkMeshQuality`` triangle / quad shape of every cell (blocks in order)."""
    import pyvista as pv
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    code = {"triangle": pv.CellType.TRIANGLE, "quad": pv.CellType.QUAD}
    grid = pv.UnstructuredGrid({code[t]: c for t, c in blocks}, np.asarray(points, float))
    q = vtk.vtkMeshQuality()
    q.SetInputData(grid)
    q.SetTriangleQualityMeasureToShape()
    q.SetQuadQualityMeasureToShape()
    q.Update()
    values = vtk_to_numpy(q.GetOutput().GetCellData().GetArray("Quality"))
    # pyvista orders the cells by type as given: the same order as ``blocks``
    return np.asarray(values, dtype=float)


def _corner_normals(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``(x_{i+1} - x_i) × (x_{i-1} - x_i)`` at each corner, ``(M, k, 3)``."""
    x = points[cells]
    return np.cross(np.roll(x, -1, axis=1) - x, np.roll(x, 1, axis=1) - x)


def cell_normals(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Unit normal of each cell (the sum of its corner normals)."""
    n = _corner_normals(points, cells).sum(axis=1)
    return n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]


def invalid_cells(points, reference, blocks, planar: bool) -> int:
    """Cells with a corner turned over against the input ``reference``: planar, a corner
    area whose sign differs from the input mesh's orientation; surfaces, a corner normal
    with a non-positive dot product with the input cell's normal."""
    bad = 0
    if planar:
        normal = sum(_corner_normals(reference, c).sum(axis=(0, 1)) for _, c in blocks)
        normal = normal / np.linalg.norm(normal)
        for _, c in blocks:
            bad += int((_corner_normals(points, c) @ normal <= 0).any(axis=1).sum())
        return bad
    for _, c in blocks:
        n0 = cell_normals(reference, c)
        dots = np.einsum("mkd,md->mk", _corner_normals(points, c), n0)
        bad += int((dots <= 0).any(axis=1).sum())
    return bad


#: Mesquite's ideal triangle (equilateral) as ``W``; the quad's is the unit square.
_W_TRI_INV = np.linalg.inv(np.array([[1.0, 0.5], [0.0, math.sqrt(3.0) / 2.0]]))


def imr_2d(points: np.ndarray, blocks: list[tuple[str, np.ndarray]], normal: np.ndarray):
    """Mesquite's ``IdealWeightInverseMeanRatio`` in the plane of ``normal``: at each corner
    ``T = A W⁻¹`` (``A``: the corner's two edges in 2-D, ``W``: the ideal element's corner),
    ``|T|²_F / (2 det T)``, averaged over the corners (triangles: the one corner of the
    2-D element). Returns ``(values, valid)``, NaN where a corner has ``det T <= 0``."""
    n = normal / np.linalg.norm(normal)
    e1 = np.cross(n, np.eye(3)[np.argmin(np.abs(n))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    uv = np.column_stack([points @ e1, points @ e2])
    values, valid = [], []
    for t, c in blocks:
        x = uv[c]
        if t == "triangle":
            A = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=-1)[:, None]
            T = A @ _W_TRI_INV
        else:
            A = np.stack([np.roll(x, -1, axis=1) - x, np.roll(x, 1, axis=1) - x], axis=-1)
            T = A
        det = np.linalg.det(T)
        ok = (det > 0).all(axis=1)
        f = np.einsum("mcij,mcij->mc", T, T) / (2.0 * np.where(det > 0, det, 1.0))
        values.append(np.where(ok, f.mean(axis=1), np.nan))
        valid.append(ok)
    return np.concatenate(values), np.concatenate(valid)


def triangles_of(blocks: list[tuple[str, np.ndarray]]) -> np.ndarray:
    """The triangles and the quads split along 0-2, ``(T, 3)``."""
    out = []
    for t, c in blocks:
        out += [c] if t == "triangle" else [c[:, [0, 1, 2]], c[:, [0, 2, 3]]]
    return np.concatenate(out)


def enclosed_volume(points: np.ndarray, blocks) -> float:
    """The volume a closed, outward surface encloses (each cell fanned from its node 0)."""
    total = 0.0
    for _, c in blocks:
        for i in range(1, c.shape[1] - 1):
            a, b, d = points[c[:, 0]], points[c[:, i]], points[c[:, i + 1]]
            total += float(np.einsum("ij,ij->i", a, np.cross(b, d)).sum()) / 6.0
    return total


def edges_of(blocks) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges ``(E, 2)`` and, per edge, its first two cells ``(E, 2)``
    (``-1`` for a boundary edge's missing second; cells numbered over the blocks in order)."""
    pairs, owner, first = [], [], 0
    for _, c in blocks:
        pairs.append(np.sort(np.stack([c, np.roll(c, -1, axis=1)], axis=-1).reshape(-1, 2), 1))
        owner.append(np.repeat(np.arange(first, first + len(c)), c.shape[1]))
        first += len(c)
    pairs, owner = np.concatenate(pairs), np.concatenate(owner)
    edges, inv = np.unique(pairs, axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    start = np.searchsorted(inv[order], np.arange(len(edges)))
    count = np.bincount(inv, minlength=len(edges))
    cells = np.full((len(edges), 2), -1)
    cells[:, 0] = owner[order[start]]
    two = count >= 2
    cells[two, 1] = owner[order[start[two] + 1]]
    return edges, cells


def feature_edges(points, blocks, angle: float | None = FEATURE_ANGLE) -> np.ndarray:
    """Edges whose two cells' normals differ by more than ``angle`` degrees, and boundary
    edges, ``(F, 2)``; ``angle=None``: the boundary edges only (planar meshes, where a
    tangled input's folded cells would otherwise read as creases)."""
    edges, cells = edges_of(blocks)
    if angle is None:
        return edges[cells[:, 1] < 0]
    normals = np.concatenate([cell_normals(points, c) for _, c in blocks])
    boundary = cells[:, 1] < 0
    a, b = normals[cells[:, 0]], normals[np.maximum(cells[:, 1], 0)]
    sharp = np.einsum("ij,ij->i", a, b) < math.cos(math.radians(angle))
    return edges[boundary | sharp]


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, chunk: int = 512):
    """The distance of each point ``p`` from the nearest of the segments ``a_j b_j``."""
    out = np.empty(len(p))
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    for s in range(0, len(p), chunk):
        q = p[s : s + chunk, None, :]
        t = np.clip(np.einsum("pjd,jd->pj", q - a[None], ab) / ab2, 0.0, 1.0)
        d = np.linalg.norm(q - (a[None] + t[..., None] * ab[None]), axis=2)
        out[s : s + chunk] = d.min(axis=1)
    return out


class Reference:
    """What every output of one input is measured against (computed once per input)."""

    def __init__(self, case: Case):
        mesh = case.mesh
        self.points = mesh.points
        self.blocks = polygon_blocks(mesh)
        self.planar = case.kind == "planar"
        self.diag = diagonal(mesh.points)
        self.shape = case.shape
        fe = feature_edges(mesh.points, self.blocks, None if self.planar else FEATURE_ANGLE)
        self.feature_nodes = np.unique(fe)
        self.feature_a, self.feature_b = mesh.points[fe[:, 0]], mesh.points[fe[:, 1]]
        self.normal = sum(_corner_normals(mesh.points, c).sum(axis=(0, 1)) for _, c in self.blocks)
        self.volume = None if self.planar else enclosed_volume(mesh.points, self.blocks)
        self._facets = None

    def facets(self):
        if self._facets is None:
            import trimesh

            self._facets = trimesh.Trimesh(self.points, triangles_of(self.blocks), process=False)
        return self._facets

    def measure(self, points: np.ndarray, imr: bool = False) -> dict[str, Any]:
        shape = vtk_shape(points, self.blocks)
        out: dict[str, Any] = {
            "shape_min": float(np.nanmin(shape)),
            "shape_mean": float(np.nanmean(shape)),
            "invalid": invalid_cells(points, self.points, self.blocks, self.planar),
        }
        if len(self.feature_nodes):
            drift = segment_distance(points[self.feature_nodes], self.feature_a, self.feature_b)
            out["feature"] = float(drift.max()) / self.diag
        if imr and self.planar:
            values, valid = imr_2d(points, self.blocks, self.normal)
            out["imr_avg"] = float(np.nanmean(values)) if valid.any() else math.nan
            out["imr_max"] = float(np.nanmax(values)) if valid.any() else math.nan
        if self.planar:
            out["off_plane"] = float(np.abs((points - self.points[0]) @ (
                self.normal / np.linalg.norm(self.normal))).max()) / self.diag  # fmt: skip
        else:
            import trimesh

            _, dist, _ = trimesh.proximity.closest_point(self.facets(), points)
            out["facet"] = float(dist.max()) / self.diag
            if self.shape is not None:
                out["cad"] = float(gm.cad_distance(self.shape, points).max()) / self.diag
            out["volume"] = enclosed_volume(points, self.blocks) / self.volume - 1.0
        return out


# -- the tools ---------------------------------------------------------------------------------


def run_gmsh(case: Case) -> list[dict[str, Any]]:
    """gmsh's 2-D optimizers in the builder's own CAD model, on the builder's mesh."""
    if case.generator is None or not peers.have("gmsh"):
        return []
    name, params = case.generator
    rows = []
    for method, niter in GMSH_METHODS:
        mesh, seconds = gm.gmsh_optimized(name, method, niter=niter, **params)
        same = mesh.num_points == case.mesh.num_points and all(
            np.array_equal(a, b) for (_, a), (_, b) in zip(polygon_blocks(mesh),
                                                           polygon_blocks(case.mesh), strict=True)
        )  # fmt: skip
        if not same:
            raise RuntimeError(f"gmsh's {method} changed the mesh of {case.name}")
        rows.append({"tool": f"gmsh {method}, niter={niter}", "seconds": seconds,
                     "points": mesh.points})  # fmt: skip
    return rows


def run_pyvista(case: Case) -> list[dict[str, Any]]:
    """pyvista's Laplacian and Taubin smoothers (their documented settings)."""
    if not peers.have("pyvista"):
        return []
    import pyvista as pv

    blocks = polygon_blocks(case.mesh)
    faces = np.concatenate(
        [np.column_stack([np.full(len(c), c.shape[1]), c]).ravel() for _, c in blocks]
    )
    poly = pv.PolyData(case.mesh.points.copy(), faces)
    poly.smooth(n_iter=1)  # VTK's first filter call loads what it needs: not timed
    rows = []
    for label, method, options in PYVISTA if case.kind == "surface" else PYVISTA_PLANAR:
        t0 = time.perf_counter()
        out = getattr(poly, method)(**options)
        seconds = time.perf_counter() - t0
        rows.append({"tool": label, "seconds": seconds, "points": np.asarray(out.points, float)})
    return rows


# ---- hepsmooth (issue 28): the one function that calls it ---------------------------------


def run_hepsmooth(mesh: hs.Mesh, boundary: str, variants: tuple) -> list[dict[str, Any]]:
    """hepsmooth on the polygon mesh (issue 28): ``smooth_mesh(mesh, method=m,
    boundary=boundary, return_info=True, **extra)`` for each ``(m, extra)`` of ``variants``,
    after a one-iteration call that compiles its passes (not timed). A method that refuses
    the input as tangled (``TangledMeshError``: invalid cells it cannot untangle) gives a
    row with the reason and no output."""
    from hepsmooth.mesh.untangle import TangledMeshError

    rows = []
    for method, extra in variants:
        label = "".join(f", {k}={v}" for k, v in extra.items())
        tool = f"hepsmooth {method}, boundary={boundary}{label}"
        try:
            hs.smooth_mesh(mesh, method=method, boundary=boundary, **extra, **WARM[method])
            t0 = time.perf_counter()
            out, info = hs.smooth_mesh(mesh, method=method, boundary=boundary,
                                       return_info=True, **extra)  # fmt: skip
            seconds = time.perf_counter() - t0
        except TangledMeshError as e:
            rows.append({"tool": tool, "note": f"refused: {str(e).splitlines()[0][:200]}"})
            continue
        rows.append({"tool": tool, "seconds": seconds, "points": np.asarray(out.points, float),
                     "iterations": getattr(info, "iterations", None)})  # fmt: skip
    return rows


def hepsmooth_rows(case: Case) -> list[dict[str, Any]]:
    """:func:`run_hepsmooth` with the case's boundary modes: planar meshes with the rim held
    and sliding, every method; surfaces sliding, every method on the default sliding
    surface (the input's facets) and ``getme`` on the curved one too
    (``slide_surface="smooth"``); Mesquite's randomized square also with ``tol=1e-7`` (its
    published result is converged further than hepsmooth's default stop)."""
    plain = tuple((m, {}) for m in HEPSMOOTH_METHODS)
    if case.kind != "planar":
        return run_hepsmooth(case.mesh, "slide", (*plain, ("getme", SMOOTH)))
    rows = run_hepsmooth(case.mesh, "hold", plain)
    if "square" in case.name:
        rows += run_hepsmooth(case.mesh, "hold", (("getme", {"tol": 1e-7}),))
    return rows + run_hepsmooth(case.mesh, "slide", plain)


def build_cases(quick: bool, mesquite: Path | None) -> list[Case]:
    cases = []
    for label, name, params, small in PLANAR_CASES:
        p = {**params, **small} if quick else dict(params)
        mesh = gm.GENERATORS_2D[name](**p)
        cases.append(Case(label, "planar", mesh, generator=(name, p)))
    for name, path in find_mesquite_files(mesquite).items():
        if quick and name != "square_quad_10_rand.vtk":
            continue
        cases.append(Case(f"Mesquite `{name}`", "planar", read_polygons(path),
                          published=MESQUITE_PUBLISHED.get(name, [])))  # fmt: skip
    for label, shape, params, small in SURFACE_CASES:
        p = {**params, **small} if quick else dict(params)
        mesh = gm.surface_mesh(shape, **p)
        cases.append(Case(label, "surface", mesh, shape=shape,
                          generator=("surface_mesh", {"shape": shape, **p})))  # fmt: skip
    return cases


def run_suite(quick: bool, mesquite: Path | None) -> list[Case]:
    cases = build_cases(quick, mesquite)
    for case in cases:
        t0 = time.perf_counter()
        ref = Reference(case)
        imr = bool(case.published) or case.name.startswith("random")
        rows = [{"tool": "input", "seconds": None, "points": case.mesh.points}]
        rows += run_gmsh(case)
        rows += run_pyvista(case)
        rows += hepsmooth_rows(case)
        for r in rows:
            if "points" in r:
                r.update(ref.measure(r.pop("points"), imr=imr))
        for tool, imr_in, imr_out, inv_in, inv_out, seconds in case.published:
            rows.append({"tool": f"Mesquite {tool} (published)", "seconds": seconds,
                         "invalid": inv_out, "imr_avg": imr_out[1] if imr_out else None,
                         "imr_max": imr_out[2] if imr_out else None,
                         "note": f"its input: IMR avg {imr_in[1]:g}, max {imr_in[2]:g}; "
                                 f"{inv_in} inverted" if imr_in else
                                 f"its input: {inv_in} inverted"})  # fmt: skip
        case.rows = rows
        print(f"[surfaces] {case.name}: {case.cells} cells, {time.perf_counter() - t0:.1f} s",
              file=sys.stderr, flush=True)  # fmt: skip
    return cases


def polygon_throughput(cells: int, iterations: int = 5) -> dict[str, float]:
    """Seconds per ``getme-simultaneous`` iteration on ``cells`` triangles (a jittered planar
    grid, boundary held), of the polygon step + quality passes alone, and of the NumPy
    reference doing the same arithmetic (one run each, after a warm-up iteration)."""
    import numba

    from hepsmooth.mesh.arrays import kernel_arrays
    from hepsmooth.mesh.loops import MeshState
    from hepsmooth.mesh.polygon_roles import polygon_roles
    from hepsmooth.testing import reference_polygons as ref

    n = max(2, round((cells / 2) ** 0.5))
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    P = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    inner = (P[:, 0] > 0) & (P[:, 0] < 1) & (P[:, 1] > 0) & (P[:, 1] < 1)
    P[inner, :2] += np.random.default_rng(SEED).uniform(-0.2, 0.2, (inner.sum(), 2)) / n
    i = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    q = np.stack([i[:-1, :-1], i[:-1, 1:], i[1:, 1:], i[1:, :-1]], -1).reshape(-1, 4)
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    mesh = hs.Mesh(P, [hs.CellBlock("triangle", tris)])
    A = kernel_arrays(mesh)
    roles = polygon_roles(mesh, A.polygons)
    state = MeshState(A, mesh.points, ~roles.fixed, roles.slider)
    state.getme_step(1.0, 1.0, 0.0)
    t0 = time.perf_counter()
    for _ in range(iterations):
        state.getme_step(1.0, 1.0, 0.0)
    iteration = (time.perf_counter() - t0) / iterations
    t0 = time.perf_counter()
    for _ in range(iterations):
        state.transform_cells("getme", (1.0, 1.0, 0.0))
        state.evaluate()
    kernels = (time.perf_counter() - t0) / iterations
    X = state.P[tris][:, :, :2]  # the reference's planar (2-D) form
    t0 = time.perf_counter()
    ref.transform(X, None, *ref.default_parameters(3, "book-examples"))
    ref.harmonic_mean_ratio(X)
    reference = time.perf_counter() - t0
    return {"cells": len(tris), "threads": numba.get_num_threads(), "iteration": iteration,
            "kernels": kernels, "reference": reference}  # fmt: skip


def _sci(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return "0" if x == 0 else f"{x:.1e}"


def _pct(x: float | None) -> str:
    return "—" if x is None else f"{100 * x:+.3f} %"


def _time(s: float | None) -> str:
    return "—" if s is None else f"{s * 1e3:.1f}"


PLANAR_HEADER = ["mesh", "cells", "tool", "time [ms]", "shape min", "shape mean", "invalid",
                 "IMR avg", "IMR max", "boundary drift / diag", "off plane / diag",
                 "note"]  # fmt: skip
SURFACE_HEADER = ["mesh", "cells", "tool", "time [ms]", "shape min", "shape mean", "invalid",
                  "max facet dist. / diag", "max CAD dist. / diag", "volume change",
                  "feature drift / diag", "note"]  # fmt: skip


def table_rows(cases: list[Case], kind: str) -> list[list[str]]:
    rows = []
    for case in cases:
        if case.kind != kind:
            continue
        for i, r in enumerate(case.rows):
            first = [case.name, case.types] if i == 0 else ["", ""]
            common = [r["tool"], _time(r.get("seconds")), fmt(r.get("shape_min"), 3),
                      fmt(r.get("shape_mean"), 3), r.get("invalid", "—")]  # fmt: skip
            if kind == "planar":
                rows.append([*first, *common, fmt(r.get("imr_avg"), 5),
                             fmt(r.get("imr_max"), 5), _sci(r.get("feature")),
                             _sci(r.get("off_plane")), r.get("note", "")])  # fmt: skip
            else:
                rows.append([*first, *common, _sci(r.get("facet")), _sci(r.get("cad")),
                             _pct(r.get("volume")), _sci(r.get("feature")),
                             r.get("note", "")])  # fmt: skip
    return rows


def imr_check_lines(cases: list[Case]) -> list[str]:
    """How far this script's IMR of Mesquite's inputs is from Mesquite's published input
    figures (the check of :func:`imr_2d`)."""
    diffs = []
    for case in cases:
        inp = case.rows[0] if case.rows else {}
        for _, imr_in, *_ in case.published:
            if imr_in and inp.get("imr_avg") is not None:
                diffs += [abs(inp["imr_avg"] / imr_in[1] - 1), abs(inp["imr_max"] / imr_in[2] - 1)]
    if not diffs:
        return []
    return [f"Check of the measure: this script's IMR avg and max of Mesquite's inputs agree "
            f"with Mesquite's published figures to {max(diffs):.1e} (relative; they are "
            "printed to 6 digits).", ""]  # fmt: skip


def surfaces_section(cfg: Any = None, mesquite: Path | None = None) -> Section:
    """The suite as a report section; ``cfg``: compare.py's Config (only ``quick``)."""
    sec = Section(TITLE)
    missing = [m for m in ("gmsh", "trimesh", "pyvista", "vtk") if not peers.have(m)]
    if missing:
        sec.lines.append(f"Not measured: needs {', '.join(missing)} (`pip install -e '.[test]'`).")
        return sec
    quick = bool(getattr(cfg, "quick", False))
    mesquite = mesquite or _env_path("MESQUITE_MESHES")
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    cases = run_suite(quick, mesquite)
    speed = polygon_throughput(10_000 if quick else 1_000_000)
    seconds, load1 = time.perf_counter() - t0, os.getloadavg()[0]
    files = [c.name for c in cases if c.name.startswith("Mesquite")]
    sec.lines += [
        "Planar meshes (z = 0) and surface meshes, 2-D cells only, made by gmsh "
        "(`hepsmooth.testing.gmsh_meshes`: `plate_with_holes_2d`, `random_quad_square`, "
        f"`surface_mesh`; interior nodes jittered by up to {JITTER:g} × their shortest edge "
        f"({QUAD_SURFACE_JITTER:g} on the part's quads), "
        f"seed {SEED}, surface nodes moved within the exact CAD surface, nodes on CAD curves "
        "kept) and Mesquite's public 2-D files ("
        + (", ".join(f[len("Mesquite "):] for f in files) + ", from `meshFiles/2D/vtk`"
           if files else "not run: no `--mesquite-meshes` / `MESQUITE_MESHES` folder") + ")"
        + ". gmsh's `Laplace2D` / `Relocate2D` run in the builder's own CAD model on the "
        "same mesh (`gmsh_meshes.gmsh_optimized`; not on Mesquite's files, which have no "
        "CAD model: loaded as a discrete surface, `createTopology()` + `createGeometry()`, "
        "gmsh 4.15.2's optimizers moved their boundary nodes by up to the square's width); "
        "pyvista's `smooth(n_iter=100)` and `smooth(n_iter=1000)` (its Surface "
        "Smoothing example: \"Smooth the surface even more\", then \"a crazy high value. Note "
        "how this causes the mesh to shrink\") and "
        "`smooth_taubin()` at its documented defaults (`n_iter=20, pass_band=0.1`), on the "
        "planar meshes `smooth` with `boundary_smoothing=False` (VTK then holds the boundary "
        "vertices: a relaxed Laplacian in the plane, relaxation factor 0.01); Mesquite's "
        f"rows are its published results ({MESQUITE_SOURCE}; its machine, its free-element "
        "IMR), not run here. hepsmooth: `getme`, `getme-simultaneous`, `laplace`, "
        "`laplace-plain`, boundary "
        "held (and sliding) on the planar meshes, sliding on the surfaces"
        + " (on the surfaces, whose default sliding surface is the input's facets, also `getme`"
        " on the curved surface through its nodes, `slide_surface=\"smooth\"`;"
        " on Mesquite's randomized square also `getme` with `tol=1e-7`).",
        "",
        f"**Speed** ({speed['cells']:,} triangles of a jittered planar grid, float64, "
        f"{speed['threads']} threads): one `getme-simultaneous` iteration (the polygon step, "
        f"node averaging, quality and the invalid-cell reset) takes {speed['iteration']:.3f} s, "
        f"{speed['cells'] / speed['iteration'] / 1e6:.1f} · 10⁶ triangles per second (goal: "
        f"≥ 10⁶); the polygon step and quality passes alone take {speed['kernels']:.3f} s, "
        f"against {speed['reference']:.2f} s for the NumPy reference's "
        f"(`testing.reference_polygons.transform` + `harmonic_mean_ratio`): kernel / reference "
        f"= 1/{speed['reference'] / speed['kernels']:.0f}.",
        "",
        "**shape**: VTK's `vtkMeshQuality` triangle / quad shape (1 ideal) over all cells; "
        "**invalid**: cells with a corner turned against the input's orientation (surfaces: "
        "a corner normal against the input cell's normal); **IMR**: Mesquite's inverse mean "
        "ratio (1 ideal, larger worse; `imr_2d`) over all cells (on Mesquite's squares every "
        "cell has a free node, as in its QualityAssessor); **drift / diag**: the largest "
        "distance of an input feature node (planar: the boundary; surfaces: dihedral angle "
        f"> {FEATURE_ANGLE:g}°) from the input's feature edges over the bounding-box "
        "diagonal; **off plane**: the largest distance of a node from the input's plane; "
        "**facet dist.**: the largest distance of an output node from the input's "
        "facets (trimesh `proximity.closest_point`; quads split along 0-2), **CAD dist.**: "
        "from the exact surface (`cad_distance`), both over the diagonal; **volume change**: "
        "the enclosed volume after / before − 1. Times: the smoothing call only, one run "
        f"(gmsh's `optimize`, pyvista's filter). This run: hepsmooth git {_git()}, "
        f"gmsh {_version('gmsh')}, pyvista {_version('pyvista')}, vtk {_version('vtk')}, "
        f"{seconds:.1f} s, "
        f"{workloads.cpu_model()}, {os.cpu_count()} cores, load average {load0:.1f} at its "
        f"start and {load1:.1f} at its end.",
        "",
        *imr_check_lines(cases),
        "### Planar meshes",
        "",
        *table(PLANAR_HEADER, table_rows(cases, "planar"), "lllrrrrrrrrl"),
        "",
        "### Surface meshes",
        "",
        *table(SURFACE_HEADER, table_rows(cases, "surface"), "lllrrrrrrrrl"),
        "",
    ]  # fmt: skip
    return sec


def _git() -> str:
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                             capture_output=True, timeout=10, check=True)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "?"
    return out.stdout.strip()


def _version(module: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(module)
    except PackageNotFoundError:
        return "?"


def _env_path(name: str) -> Path | None:
    value = os.environ.get(name)
    return Path(value) if value else None


def update_docs(sec: Section, path: Path = ROOT / "docs" / "benchmarks.md") -> None:
    """Write ``sec`` into the report: replace the section of the same title (up to the next
    ``## `` heading), else append it."""
    text = path.read_text(encoding="utf-8")
    block = "\n".join(sec.markdown()) + "\n"
    pattern = re.compile(rf"^## {re.escape(sec.title)}\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(lambda _: block, text, count=1) if pattern.search(text) else (
        text.rstrip("\n") + "\n\n" + block)  # fmt: skip
    path.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small meshes (checks the script)")
    p.add_argument("--mesquite-meshes", type=Path, help="folder holding Mesquite's meshFiles")
    p.add_argument("--threads", type=int, default=2, help="numba threads (default 2)")
    p.add_argument("--output", help="write the section here (default: stdout)")
    p.add_argument("--update-docs", action="store_true",
                   help="write the section into docs/benchmarks.md")  # fmt: skip
    args = p.parse_args(argv)
    with workloads.numba_threads(args.threads):
        sec = surfaces_section(argparse.Namespace(quick=args.quick), args.mesquite_meshes)
    emit("\n".join(sec.markdown()) + "\n", args.output)
    if args.update_docs:
        update_docs(sec)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

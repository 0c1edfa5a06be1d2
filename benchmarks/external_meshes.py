"""External meshes of every cell type: hepsmooth's mesh methods vs gmsh's optimizers and Mmg.

The meshes come from gmsh (``hepsmooth.testing.gmsh_meshes``: written by gmsh as
``.msh`` 4.1, read back with ``hepsmooth.read``): hexahedra only, hexahedra +
pyramids + tets, wedges + tets, and tets only. Each one's interior is distorted
(``distort_interior``, valid); then every method of ``MESH_METHODS`` smooths it,
gmsh's ``optimize`` runs on the same mesh regenerated inside gmsh with the same
distorted nodes, and Mmg3d on the tet-only mesh. Every output is measured by the
same code: the new quality (``hs.cell_quality``: corner quality for hexahedra,
wedges and pyramids), the old one (``reference_mesh.decomposition_quality``: mean
decomposition-tet mean ratio), invalid cells by the NumPy reference, and VTK's
scaled Jacobian::

    python benchmarks/external_meshes.py           # prints the section's markdown
    python benchmarks/external_meshes.py --quick   # small meshes (checks the script)

Also a section of ``compare.py`` (``--sections external``).
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import peers
from sections import Goal, Section, fmt, section_main, table

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.io.vtk_types import vtk_id_of
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.methods import MESH_METHODS, METHODS
from hepsmooth.testing import gmsh_meshes as gm
from hepsmooth.testing import reference_mesh as rm

#: Interior nodes move by up to DISTORT × their shortest edge (uniform in a ball), seeded.
DISTORT = 0.5
SEED = 1
#: ``(generator, size parameters, what it is)``: 2 000 - 6 000 cells each.
CASES = (
    ("hex_sphere", {"h": 0.3}, "OCC sphere, tets split into 4 hexahedra each"),
    ("hybrid_box", {"h": 0.12}, "transfinite hex cube + tet cube, pyramids between"),
    ("extruded_tet_wedge", {"h": 0.1}, "3 extruded prism layers under tets (gmsh t3)"),
    ("tet_sphere", {"h": 0.18}, "OCC sphere of tets"),
)
#: ``--quick`` (compare.py's too): a few hundred cells each.
QUICK_SIZES = {
    "hex_sphere": 0.7,
    "hybrid_box": 0.25,
    "extruded_tet_wedge": 0.25,
    "tet_sphere": 0.3,
}
#: gmsh's 3D optimizers tried ("": gmsh's default).
GMSH_METHODS = ("", "Relocate3D", "Netgen")
#: Why gmsh's default optimizer changes nothing on a mesh without tets (it says nothing).
_NO_TETS = "its default 3D optimizer works on tets only, and this mesh has none"
#: Nodes count as moved when a coordinate changed by more than this: gmsh writes 16 digits,
#: Mmg scales coordinates internally (both change the last bits of unmoved nodes).
MOVED = 1e-12
SHORT = {"hexahedron": "hex", "pyramid": "pyr", "wedge": "wedge", "tetra": "tet"}


# -- measures ---------------------------------------------------------------------------------


def volume_types(mesh: hs.Mesh) -> list[str]:
    return [t for t in mesh.cell_types if t in CELL_TYPES]


def invalid_cells(mesh: hs.Mesh) -> int:
    """Invalid cells by NumPy: a corner Jacobian <= 0 or a decomposition tet <= 0."""
    bad = 0
    for t in volume_types(mesh):
        X = mesh.points[mesh.cells(t)]
        ok = (rm.corner_determinants(X, t) > 0.0).all(axis=1) & rm.quality(X, t)[1]
        bad += int((~ok).sum())
    return bad


def vtk_scaled_jacobian(mesh: hs.Mesh) -> float:
    """The smallest VTK (Verdict) scaled Jacobian over all cells, each type on its own grid."""
    import pyvista as pv
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkMeshQuality

    setters = {
        "tetra": "SetTetQualityMeasureToScaledJacobian",
        "pyramid": "SetPyramidQualityMeasureToScaledJacobian",
        "wedge": "SetWedgeQualityMeasureToScaledJacobian",
        "hexahedron": "SetHexQualityMeasureToScaledJacobian",
    }
    smallest = math.inf
    for t in volume_types(mesh):
        cells = mesh.cells(t)
        conn = np.hstack([np.full((len(cells), 1), cells.shape[1]), cells]).ravel()
        types = np.full(len(cells), vtk_id_of(t), dtype=np.uint8)
        f = vtkMeshQuality()
        f.SetInputData(pv.UnstructuredGrid(conn, types, mesh.points))
        getattr(f, setters[t])()
        f.Update()
        q = vtk_to_numpy(f.GetOutput().GetCellData().GetArray("Quality"))
        smallest = min(smallest, float(q.min()))
    return smallest


@dataclass
class Result:
    """One tool's output, measured by the same code as every other."""

    tool: str
    seconds: float
    new_min: float
    new_mean: float
    old_min: float
    old_mean: float
    type_min: dict[str, float]
    invalid: int | None
    sj_min: float
    note: str = ""

    def row(self) -> list[str]:
        mins = ", ".join(f"{SHORT[t]} {fmt(q, 3)}" for t, q in self.type_min.items())
        return [
            self.tool,
            fmt(self.seconds, 3),
            fmt(self.new_min, 3),
            fmt(self.new_mean, 4),
            fmt(self.old_min, 3),
            fmt(self.old_mean, 4),
            mins,
            "—" if self.invalid is None else str(self.invalid),
            fmt(self.sj_min, 3),
            self.note,
        ]


def measure(tool: str, mesh: hs.Mesh, seconds: float, note: str = "") -> Result:
    new = hs.cell_quality(mesh, energy=False)
    old = {t: rm.decomposition_quality(mesh.points[mesh.cells(t)], t)[0] for t in new}
    q_new = np.concatenate([c.quality for c in new.values()])
    q_old = np.concatenate(list(old.values()))
    return Result(
        tool,
        seconds,
        float(q_new.min()),
        float(q_new.mean()),
        float(q_old.min()),
        float(q_old.mean()),
        {t: float(c.quality.min()) for t, c in new.items()},
        invalid_cells(mesh),
        vtk_scaled_jacobian(mesh),
        note,
    )


def na(tool: str, why: str) -> Result:
    nan = math.nan
    return Result(tool, nan, nan, nan, nan, nan, {}, None, nan, f"n/a: {why}")


# -- the tools ----------------------------------------------------------------------------


def hepsmooth_results(mesh: hs.Mesh) -> list[Result]:
    """Every method of ``MESH_METHODS`` with its defaults (boundary fixed)."""
    out = []
    for method in MESH_METHODS:
        t0 = time.perf_counter()
        smoothed, info = hs.smooth_mesh(mesh, method, return_info=True)
        seconds = time.perf_counter() - t0
        phases = METHODS[method].phases
        steps = [f"{info.iterations} it."] if set(phases) - {"sequential"} else []
        steps += [f"{info.sequential_steps} seq. steps"] if "sequential" in phases else []
        reported = info.after["all"].invalid
        note = " + ".join(steps) + ("" if info.converged else ", at its limit")
        result = measure(f"hepsmooth {method}", smoothed, seconds, note)
        if reported != result.invalid:
            result.note += f"; **reports {reported} invalid, NumPy counts {result.invalid}**"
        out.append(result)
    return out


def _gmsh_nodes(gmsh: Any) -> np.ndarray:
    """The current model's node coordinates in tag order (tags 1..P, checked)."""
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    tags = np.asarray(tags, dtype=np.int64)
    if not np.array_equal(tags, np.arange(1, len(tags) + 1)):
        raise RuntimeError("gmsh's node tags are not 1..P in order")
    return np.asarray(xyz, dtype=np.float64).reshape(-1, 3)


def gmsh_result(name: str, params: dict, start: hs.Mesh, distorted: hs.Mesh, method: str):
    """``gmsh.model.mesh.optimize(method)`` on the mesh regenerated in gmsh, nodes distorted.

    The regenerated mesh must be ``start`` (same nodes within gmsh's 16 written digits,
    same order: the file lists them in tag order); the nodes ``distorted`` moved get its
    coordinates; only ``optimize`` is timed; the result is written by gmsh and read back.
    """
    tool = peers.gmsh_label(method)
    moved = np.flatnonzero(np.any(distorted.points != start.points, axis=1))
    with gm.meshed(name, **params) as gmsh:
        xyz = _gmsh_nodes(gmsh)
        if xyz.shape != start.points.shape or np.abs(xyz - start.points).max() > MOVED:
            raise RuntimeError(f"gmsh regenerated a different {name} mesh")
        for i in moved.tolist():
            gmsh.model.mesh.setNode(i + 1, distorted.points[i].tolist(), [])
        gmsh.logger.start()
        t0 = time.perf_counter()
        try:
            gmsh.model.mesh.optimize(method, niter=1)
        except Exception as exc:  # gmsh raises a plain Exception with its message
            return na(tool, f"gmsh: {str(exc).strip()[:80]}")
        finally:
            seconds = time.perf_counter() - t0
            log = gmsh.logger.get()
            gmsh.logger.stop()
        out = gm.write_and_read(gmsh, name, check=False)
    skipped = [re.sub(r"^\w+\s*:\s*", "", line) for line in log if "Skipping" in line]
    same_nodes = out.num_points == distorted.num_points
    if same_nodes:
        shift = np.abs(out.points - distorted.points).max(axis=1)
        if not (shift > MOVED).any() and _same_cells(out, distorted):
            why = skipped[0] if skipped else (_NO_TETS if "tetra" not in out.cell_types else "")
            return na(tool, f"gmsh changed nothing: {why or 'it gave no reason'}")
        boundary = distorted.boundary_nodes()
        k = int((shift > MOVED).sum())
        note = f"{k} node{'s' * (k != 1)} moved"
        if (shift[boundary] > MOVED).any():
            note += f", {int((shift[boundary] > MOVED).sum())} of them on the boundary"
        if not _same_cells(out, distorted):
            note += f"; cells changed ({_counts(distorted)} → {_counts(out)})"
    else:
        note = f"remeshed: {distorted.num_points} → {out.num_points} nodes, {_counts(out)}"
    return measure(tool, out, seconds, note)


def _same_cells(a: hs.Mesh, b: hs.Mesh) -> bool:
    ta, tb = volume_types(a), volume_types(b)
    return sorted(ta) == sorted(tb) and all(
        np.array_equal(np.sort(np.sort(a.cells(t), 1), 0), np.sort(np.sort(b.cells(t), 1), 0))
        for t in ta
    )


def _counts(mesh: hs.Mesh) -> str:
    return " + ".join(f"{len(mesh.cells(t))} {SHORT[t]}" for t in volume_types(mesh))


def mmg_results(mesh: hs.Mesh) -> list[Result]:
    """Mmg3d (``peers.mmg_optimize``: ``-optim -noinsert -nosurf``) on a tet-only mesh."""
    tets = peers.orient(mesh.points, mesh.cells("tetra"))
    out = []
    for swaps, tool in ((False, "Mmg -optim -noinsert -noswap"), (True, "Mmg -optim -noinsert")):
        if not peers.have("mmgpy"):
            out.append(na(tool, "mmgpy is not installed"))
            continue
        P, T, seconds = peers.mmg_optimize(mesh.points, tets, swaps=swaps)
        result = measure(tool, hs.Mesh(P, [hs.CellBlock("tetra", T)]), seconds)
        same = T.shape == tets.shape and np.array_equal(np.sort(T, 1), np.sort(tets, 1))
        result.note = "same tets" if same else f"tets changed ({len(tets)} → {len(T)})"
        if len(P) == mesh.num_points:
            boundary = mesh.boundary_nodes()
            shift = np.abs(P[boundary] - mesh.points[boundary]).max(axis=1)
            if (shift > MOVED).any():
                result.note += f", {int((shift > MOVED).sum())} boundary nodes moved"
        out.append(result)
    return out


# -- the section ------------------------------------------------------------------------------


def warm_up(quick_meshes: dict[str, hs.Mesh]) -> None:
    """Compile (or load) every method's kernels for every cell type: not timed."""
    for mesh in quick_meshes.values():
        small = distort_interior(mesh, DISTORT, seed=SEED, edge=gm.shortest_edges(mesh))
        for method in MESH_METHODS:
            limits = {"max_steps": 200} if method == "getme-sequential" else {"max_iter": 2}
            if method == "getme":
                limits["max_steps"] = 200
            hs.smooth_mesh(small, method, **limits)
        hs.cell_quality(small)


def case_lines(name: str, params: dict, what: str) -> tuple[list[str], list[Result]]:
    t0 = time.perf_counter()
    start = gm.GENERATORS[name](**params)
    made = time.perf_counter() - t0
    distorted = distort_interior(start, DISTORT, seed=SEED, edge=gm.shortest_edges(start))
    interior = start.num_points - len(start.boundary_nodes())
    moved = int(np.any(distorted.points != start.points, axis=1).sum())
    results = [measure("input (distorted)", distorted, math.nan, "")]
    smoothed = hepsmooth_results(distorted)
    results += smoothed
    results += [gmsh_result(name, params, start, distorted, m) for m in GMSH_METHODS]
    if volume_types(start) == ["tetra"]:
        results += mmg_results(distorted)
    size = ", ".join(f"{k} = {v}" for k, v in params.items())
    lines = [
        f"### `{name}({size})`: {_counts(start)}",
        "",
        f"{what}; {start.num_points} nodes, {interior} interior ({moved} moved); "
        f"generated, written and read back in {made:.2f} s.",
        "",
        *table(
            [
                "tool",
                "time [s]",
                "min q",
                "mean q",
                "min q old",
                "mean q old",
                "min q by type",
                "invalid",
                "min VTK SJ",
                "note",
            ],
            [r.row() for r in results],
            "lrrrrrlrrl",
        ),
        "",
    ]
    return lines, smoothed


def external_section(cfg: Any = None) -> Section:
    """The external meshes, every tool; ``cfg``: compare.py's Config (only ``quick`` is used)."""
    sec = Section("External meshes of every cell type (gmsh)")
    if not peers.have("gmsh"):
        sec.lines.append("Not measured: needs gmsh (`pip install -e '.[test]'`).")
        sec.goals.append(Goal(GOAL, None, "<=", 0))
        return sec
    quick = bool(getattr(cfg, "quick", False))
    cases = [(n, {"h": QUICK_SIZES[n]} if quick else p, w) for n, p, w in CASES]
    warm_up({n: gm.GENERATORS[n](QUICK_SIZES[n]) for n in QUICK_SIZES})
    sec.lines += [
        "Meshes made by gmsh, written by gmsh as `.msh` 4.1 and read back with `hs.read` "
        "(`hepsmooth.testing.gmsh_meshes`); interior nodes moved by up to "
        f"{DISTORT} × their shortest edge (`distort_interior(seed={SEED})`, every cell still "
        "valid); boundary fixed. hepsmooth's defaults also hold the nodes between gmsh's "
        "volumes (the hybrid box's hex/tet face, the extrusion's prism/tet face: regions by "
        "`gmsh:geometrical`) and of gmsh's tagged surface cells there, so its minimum is "
        "lower than with those nodes free (earlier runs: extrusion 0.554, now 0.340). "
        "Each tool's output is measured by the same code: "
        "**q** = `hs.cell_quality` (tets: mean ratio; hexahedra, wedges, pyramids: harmonic "
        "mean of the corner mean ratios against the regular cell), **q old** = "
        "`reference_mesh.decomposition_quality` (mean decomposition-tet mean ratio / its "
        "best value, hepsmooth's measure before corner quality), **invalid** = cells with "
        "a corner Jacobian or decomposition tet <= 0 (NumPy), **min VTK SJ** = the "
        "smallest scaled Jacobian by VTK's `vtkMeshQuality`. Wall time of the smoothing "
        "call only, one run. hepsmooth: `smooth_mesh` defaults. gmsh: `optimize(method, "
        "niter=1)` on the same mesh regenerated inside gmsh with the distorted node "
        "coordinates. Mmg (tets only): `peers.mmg_optimize`.",
        "",
    ]
    invalid = 0
    for name, params, what in cases:
        lines, smoothed = case_lines(name, params, what)
        sec.lines += lines
        invalid += sum(r.invalid for r in smoothed)
    sec.lines += [
        "- gmsh `Netgen` skips every mesh that has a cell other than a tet in the region it "
        "optimizes, and on tet regions inserts/removes nodes: its quality is not a smoothing "
        "result. gmsh `UntangleMeshGeometry` was tried too (gmsh 4.15.2, twice): 31-49 s "
        "on the 2 100-cell hybrid box (h = 0.15, same distortion), moving boundary nodes "
        "and leaving 9 invalid hexahedra (mean q of the pyramids 0.05); not run here.",
    ]
    sec.goals.append(Goal(GOAL, invalid, "<=", 0))
    return sec


GOAL = "hepsmooth: invalid cells after smoothing the external gmsh meshes (all methods)"


def main(argv=None) -> int:
    return section_main(external_section, __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(main())

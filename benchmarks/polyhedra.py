"""Polyhedral meshes: a distorted median dual and a distorted hexagonal-prism honeycomb.

Both meshes start from a known good mesh, are distorted (``distort_interior``: every
interior node moved randomly by up to ``DISTORT`` × its shortest edge, all cells kept
valid), then smoothed with every mesh method of hepsmooth. The undistorted mesh's mean
quality is the reference: the goal is that GETMe recovers at least 99 % of it.

* **median dual** (``hepsmooth.mesh.dual.median_dual``) of gmsh's tet mesh of the unit
  cube (``peers.box_tet_mesh``), the way users get polyhedral meshes; its boundary
  cells that are not star-shaped about their vertex centroid are held (docs/spec.md
  §4.6) and counted.
* **prism honeycomb** (``hepsmooth.mesh.generate.prism_honeycomb``): regular hexagonal
  prisms (VTK type 16).

::

    python benchmarks/polyhedra.py           # prints the section's markdown
    python benchmarks/polyhedra.py --quick   # small meshes (checks the script)

Also a section of ``compare.py`` (``--sections polyhedra``).
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
import peers
from sections import Goal, Section, fmt, section_main, table

import hepsmooth as hs
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.generate import distort_interior, prism_honeycomb, shortest_edges
from hepsmooth.methods import MESH_METHODS, METHODS

#: gmsh size of the tet cube whose dual is measured: h = 0.021 gave 87 444 dual cells,
#: h = 0.020 about 10^5.
DUAL_H, QUICK_DUAL_H = 0.0200, 0.15
#: Prism honeycomb columns x rows x layers.
PRISMS, QUICK_PRISMS = (40, 40, 20), (5, 5, 3)
DISTORT = 0.3
RECOVERY_GOAL = 99.0  # percent of the undistorted mean quality
#: Sequential steps for the methods with a sequential phase (about one per cell).
STEPS_PER_CELL = 1.0
#: Smart-Laplacian sweeps on the dual: each tests every node against all its cells (~50
#: tets each), ~15 s a sweep at 10^5 cells on 2 cores, and it runs until the mean gains
#: < 1e-4 (2026-12-15: 74 s in all at 2·10^4 cells); capped so the report stays minutes.
DUAL_LAPLACE_SWEEPS = 5


def _stats(mesh: hs.Mesh) -> tuple[float, float, int]:
    """``(mean, min, invalid)`` quality over every measured cell."""
    q = hs.cell_quality(mesh, energy=False)
    values = np.concatenate([c.quality for c in q.values()])
    valid = np.concatenate([c.valid for c in q.values()])
    return float(values.mean()), float(values.min()), int((~valid).sum())


def _dual(h: float) -> hs.Mesh:
    points, tets = peers.box_tet_mesh(h)
    return median_dual(points, tets)


def _smooth_all(
    name: str, good: hs.Mesh, bad: hs.Mesh, laplace_sweeps: int | None = None
) -> tuple[list[list[Any]], dict]:
    """One row per method: time, quality after, recovery of the undistorted mean."""
    ref_mean, ref_min, _ = _stats(good)
    mean0, min0, inv0 = _stats(bad)
    rows = [[name, "undistorted", "—", fmt(ref_mean, 4), fmt(ref_min, 4), "100.0", "0", "—"]]
    rows.append([name, "distorted", "—", fmt(mean0, 4), fmt(min0, 4),
                 fmt(100 * mean0 / ref_mean, 1), str(inv0), "—"])  # fmt: skip
    recovered = {}
    steps = int(STEPS_PER_CELL * bad.num_cells)
    for method in MESH_METHODS:
        t0 = time.perf_counter()
        with warnings.catch_warnings():  # the held cells' warning: counted in the table
            warnings.simplefilter("ignore", RuntimeWarning)
            sweeps = laplace_sweeps if method == "laplace" else None
            out, info = hs.smooth_mesh(bad, method, return_info=True,
                                       **_steps(method, steps, sweeps))  # fmt: skip
        seconds = time.perf_counter() - t0
        mean, minimum, invalid = _stats(out)
        recovered[method] = 100 * mean / ref_mean
        held = info.held["unsupported"]
        rows.append([name, f"`{method}`", fmt(seconds, 1), fmt(mean, 4), fmt(minimum, 4),
                     fmt(recovered[method], 1), str(invalid), str(held)])  # fmt: skip
    return rows, recovered


def _steps(method: str, steps: int, iterations: int | None = None) -> dict:
    """``smooth_mesh``'s limits for ``method``: only those its phases take."""
    phases = METHODS[method].phases
    kw = {"max_steps": steps} if "sequential" in phases else {}
    if iterations is not None and set(phases) - {"sequential"}:
        kw["max_iter"] = iterations
    return kw


def _warm_up() -> None:
    """Compile (or load from numba's cache) every method's passes on a small dual first."""
    small = _dual(QUICK_DUAL_H)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for method in MESH_METHODS:
            hs.smooth_mesh(small, method, **_steps(method, 10, 2))


def polyhedra_section(cfg: Any) -> Section:
    quick = bool(getattr(cfg, "quick", False))
    h = QUICK_DUAL_H if quick else DUAL_H
    sec = Section("Polyhedral meshes: median dual and prism honeycomb (issue 13)")
    _warm_up()
    t0 = time.perf_counter()
    dual = _dual(h)
    build = time.perf_counter() - t0
    bad_dual = distort_interior(dual, DISTORT, seed=1, edge=shortest_edges(dual))
    nx, ny, nz = QUICK_PRISMS if quick else PRISMS
    prisms = prism_honeycomb(nx, ny, nz)
    bad_prisms = prism_honeycomb(nx, ny, nz, distort=DISTORT, seed=1)
    sweeps = None if quick else DUAL_LAPLACE_SWEEPS
    rows, rec_dual = _smooth_all(f"dual ({dual.num_cells} cells)", dual, bad_dual, sweeps)
    more, rec_prisms = _smooth_all(f"prisms ({prisms.num_cells} cells)", prisms, bad_prisms)
    sec.lines += [
        f"The median dual of gmsh's tet cube (h = {h}): {dual.num_cells} general polyhedra,"
        f" {dual.num_points} nodes, built in {build:.1f} s (gmsh + `median_dual`). The prism"
        f" honeycomb: {nx} × {ny} × {nz} hexagonal prisms. Both distorted by up to"
        f" {DISTORT} × each node's shortest edge (interior nodes only; every cell stays"
        " valid), then smoothed with default settings, the boundary fixed; methods with a"
        f" sequential phase get {STEPS_PER_CELL:g} step per cell, the smart Laplacian at most"
        f" {DUAL_LAPLACE_SWEEPS} sweeps on the dual. `recovered`: mean quality"
        " as a percentage of the undistorted mesh's; `held`: nodes held because their cell"
        " is not star-shaped about its vertex centroid (docs/spec.md §4.6); `invalid`: cells"
        " hepsmooth's measure rejects, which are those same held cells (they keep their"
        " nodes, so they stay as they came; VTK and the divergence theorem give them"
        " positive volume).",
        "",
        *table(
            ["mesh", "method", "seconds", "mean q", "min q", "recovered %", "invalid", "held"],
            rows + more,
            "llrrrrrr",
        ),
    ]
    for label, rec in (("median dual", rec_dual), ("prism honeycomb", rec_prisms)):
        sec.goals.append(
            Goal(
                f"GETMe recovers the undistorted mean quality, {label} (%)",
                rec["getme"],
                ">=",
                RECOVERY_GOAL,
            )
        )
    return sec


if __name__ == "__main__":
    raise SystemExit(section_main(polyhedra_section, __doc__))

"""Boundary layers kept (docs/spec.md §4.10): gmsh's prism boundary layer through every method.

gmsh extrudes the unit square into 12 wedge layers (first 0.001, growth 1.3, triangles of
size 0.1) under a tet box (``gmsh_meshes.extruded_tet_wedge``), written as ``.msh`` and
read back. Each method smooths it undistorted and with node noise (``distort_interior``,
0.3 × each node's shortest edge, seed 3), with ``layers="auto"`` (the default) and
``"free"`` (every cell pulled toward the regular one, as before). Heights are measured per
wedge from its triangles' node z (the plate is flat), against the design; growth is the
median over the columns of height(k + 1) / height(k)::

    python benchmarks/layers.py [--quick] [--output FILE]
"""

from __future__ import annotations

import argparse

import numpy as np
import sections

import hepsmooth as hs
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.testing import gmsh_meshes as gm

LAYERS, GROWTH, FIRST = 12, 1.3, 0.001
THICKNESS = FIRST * (GROWTH**LAYERS - 1) / (GROWTH - 1)
RUNS = (("getme", {}), ("getme", {"layers": "free"}),
        ("getme", {"layers": "free", "boundary": "slide"}),
        ("getme-simultaneous", {}), ("getme-simultaneous", {"layers": "free"}),
        ("laplace", {}), ("laplace", {"layers": "free"}))  # fmt: skip


def wedge_levels(plate: hs.Mesh, design: np.ndarray) -> np.ndarray:
    """``(columns, LAYERS)``: the wedges of each level of the undistorted plate, in the same
    column order on every level (sorted by their bottom centroid's x, y)."""
    w = plate.cells("wedge")
    bottom = plate.points[w[:, :3]].mean(axis=1)
    level = np.searchsorted(np.r_[0.0, np.cumsum(design)], bottom[:, 2] + 1e-9) - 1
    order = np.lexsort((np.round(bottom[:, 1], 9), np.round(bottom[:, 0], 9), level))
    return order.reshape(LAYERS, -1).T


def wedge_heights(mesh: hs.Mesh, levels: np.ndarray) -> np.ndarray:
    """``(columns, LAYERS)`` heights of the wedges ``levels`` from their nodes' z."""
    w = mesh.cells("wedge")
    z = mesh.points[:, 2]
    h = z[w[:, 3:]].mean(axis=1) - z[w[:, :3]].mean(axis=1)
    return h[levels]


def row(name: str, mesh: hs.Mesh, design: np.ndarray, levels: np.ndarray,
        seconds: float | None = None) -> list[str]:  # fmt: skip
    H = wedge_heights(mesh, levels)
    first = H[:, 0] / design[0]
    growth = np.median(H[:, 1:] / H[:, :-1], axis=0)
    err = np.abs(H / design - 1).max(axis=0)
    q = hs.cell_quality(mesh, energy=False)
    qmin = min(float(c.quality.min()) for c in q.values())
    invalid = sum(int((~c.valid).sum()) for c in q.values())
    return [name, f"{np.median(first):.3f} / {first.min():.3f} / {first.max():.3f}",
            f"{growth[0]:.3f}", f"{np.abs(growth - GROWTH).max() / GROWTH * 100:.1f} %",
            f"{100 * err[:10].max():.1f} %", f"{qmin:.3f}", str(invalid),
            "—" if seconds is None else f"{seconds:.2f}"]  # fmt: skip


HEADER = ("mesh / method", "first height / design: median / min / max", "growth 1→2",
          "worst growth error", "worst height error, levels 1-10", "min q", "invalid",
          "s")  # fmt: skip


def table(quick: bool = False) -> str:
    plate = gm.extruded_tet_wedge(h=0.2 if quick else 0.1, layers=LAYERS, thickness=THICKNESS,
                                  growth=GROWTH)  # fmt: skip
    design = gm.layer_heights(LAYERS, THICKNESS, GROWTH)
    levels = wedge_levels(plate, design)
    rows = []
    runs = RUNS[:2] if quick else RUNS
    for label, mesh in (("undistorted", plate), ("noisy", distort_interior(plate, 0.3, seed=3))):
        rows.append(row(f"{label}: input", mesh, design, levels))
        for method, kw in runs:
            out, seconds = sections.timed(lambda m=mesh, a=method, k=kw: hs.smooth_mesh(m, a, **k))
            name = f"{label}: {method} " + " ".join(f"{k}={v}" for k, v in kw.items())
            rows.append(row(name, out, design, levels, seconds))
    return "\n".join(sections.table(HEADER, rows)) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a coarse plate, two runs (smoke)")
    p.add_argument("--output", help="write the table here (default: stdout)")
    args = p.parse_args(argv)
    sections.emit(table(args.quick), args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Boundary layers kept (docs/spec.md §4.10): gmsh's prism boundary layer through every method.

gmsh extrudes the unit square into 12 wedge layers (first 0.001, growth 1.3, triangles of
size 0.1) under a tet box (``gmsh_meshes.extruded_tet_wedge``), written as ``.msh`` and
read back. Each method smooths it undistorted and with node noise (``distort_interior``,
0.3 × each node's shortest edge, seed 3), with ``layers="auto"`` (the default) and
``"free"`` with ``target="regular"`` (every cell pulled toward the regular one, as before);
``getme layers=free`` alone keeps the default target (``auto``: the initial one, no
sliding). Heights are measured per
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
#: ``layers="free"`` with the regular target: every cell pulled toward the regular one (as
#: before layers and targets); ``layers="free"`` alone: the layers kept by the targets of
#: the default (``auto`` → ``initial``, docs/spec.md §4.11) without sliding.
FREE = {"layers": "free", "target": "regular"}
RUNS = (("getme", {}), ("getme", FREE), ("getme", {"layers": "free"}),
        ("getme", {**FREE, "boundary": "slide"}),
        ("getme-simultaneous", {}), ("getme-simultaneous", FREE),
        ("laplace", {}), ("laplace", FREE))  # fmt: skip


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


def measure(mesh: hs.Mesh, design: np.ndarray, levels: np.ndarray) -> dict[str, float]:
    """The row's numbers: first height / design (median, min, max), growth 1→2, the worst
    growth error and height error of levels 1-10 (fractions), min quality, invalid cells."""
    H = wedge_heights(mesh, levels)
    first = H[:, 0] / design[0]
    growth = np.median(H[:, 1:] / H[:, :-1], axis=0)
    q = hs.cell_quality(mesh, energy=False)
    return {"first": (float(np.median(first)), float(first.min()), float(first.max())),
            "growth12": float(growth[0]),
            "growth_error": float(np.abs(growth - GROWTH).max() / GROWTH),
            "height_error": float(np.abs(H[:, :10] / design[:10] - 1).max()),
            "min_q": min(float(c.quality.min()) for c in q.values()),
            "invalid": sum(int((~c.valid).sum()) for c in q.values())}  # fmt: skip


def row(name: str, m: dict[str, float], seconds: float | None = None) -> list[str]:
    return [name, " / ".join(f"{x:.3f}" for x in m["first"]), f"{m['growth12']:.3f}",
            f"{100 * m['growth_error']:.1f} %", f"{100 * m['height_error']:.1f} %",
            f"{m['min_q']:.3f}", str(m["invalid"]),
            "—" if seconds is None else f"{seconds:.2f}"]  # fmt: skip


HEADER = ("mesh / method", "first height / design: median / min / max", "growth 1→2",
          "worst growth error", "worst height error, levels 1-10", "min q", "invalid",
          "s")  # fmt: skip


def results(quick: bool = False) -> list[tuple[str, dict[str, float], float | None]]:
    """``(row name, measure(), seconds)`` of the input and every run, undistorted and noisy."""
    plate = gm.extruded_tet_wedge(h=0.2 if quick else 0.1, layers=LAYERS, thickness=THICKNESS,
                                  growth=GROWTH)  # fmt: skip
    design = gm.layer_heights(LAYERS, THICKNESS, GROWTH)
    levels = wedge_levels(plate, design)
    out = []
    runs = RUNS[:2] if quick else RUNS
    for label, mesh in (("undistorted", plate), ("noisy", distort_interior(plate, 0.3, seed=3))):
        out.append((f"{label}: input", measure(mesh, design, levels), None))
        for method, kw in runs:
            smoothed, seconds = sections.timed(lambda m=mesh, a=method, k=kw:
                                               hs.smooth_mesh(m, a, **k))  # fmt: skip
            name = f"{label}: {method} " + " ".join(f"{k}={v}" for k, v in kw.items())
            out.append((name, measure(smoothed, design, levels), seconds))
    return out


def table(quick: bool = False) -> str:
    rows = [row(name, m, s) for name, m, s in results(quick)]
    return "\n".join(sections.table(HEADER, rows)) + "\n"


def layers_section(cfg: object = None) -> sections.Section:
    """The table and the goals of issue 25 that this mesh measures (``compare.py``)."""
    found = results(bool(getattr(cfg, "quick", False)))
    res = {name.strip(): m for name, m, _ in found}
    sec = sections.Section("Boundary layers")
    sec.lines += [__doc__.split("\n\n")[1].replace("\n", " "), ""]
    sec.lines += sections.table(HEADER, [row(n.strip(), m, s) for n, m, s in found])
    kept, noisy = res["undistorted: getme"], res["noisy: getme"]
    start = res["noisy: input"]
    sec.goals += [
        sections.Goal("undistorted plate, getme: worst layer height change", kept["height_error"],
                      "<=", 0.01),
        sections.Goal("noisy plate, getme: worst first-layer height error",
                      max(abs(x - 1) for x in noisy["first"]), "<=", 0.05),
        sections.Goal("noisy plate, getme: worst growth error (median per level)",
                      noisy["growth_error"], "<=", 0.02),
        sections.Goal("noisy plate, getme: min q after / before", noisy["min_q"] / start["min_q"],
                      ">=", 1.0),
    ]  # fmt: skip
    return sec


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a coarse plate, two runs (smoke)")
    p.add_argument("--output", help="write the table here (default: stdout)")
    args = p.parse_args(argv)
    sections.emit(table(args.quick), args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Targets (issue 25): boundary layers and graded sizes kept, measured against each cell's target.

The meshes (gmsh, written as ``.msh`` and read back; ``hepsmooth.testing.gmsh_meshes``):

* plate: 12 wedge layers (first 0.001, growth 1.3) under a tet box (``extruded_tet_wedge``);
* pipe: 5 wedge layers grown inward from a cylinder wall around a tet core
  (``extruded_cylinder_layers``, gmsh's ``extrudeBoundaryLayer``);
* hex box: 8 hexahedron layers (growth 1.3, 0.1 thick) under uniform hexahedra
  (``hex_layer_box``);
* hybrid: hexahedron and wedge layers, a tet core, pyramids between (``layered_hybrid_box``);
* graded box / graded distance: tets of the unit cube graded 10:1 by a box field and by a
  distance field (``graded_cube``).

Each is smoothed as it is ("undistorted") and with node noise (``distort_interior``, 0.3 ×
each node's shortest edge, seed 3) by ``getme``, ``getme-simultaneous`` and ``laplace``
with each target (``regular``, ``auto``, ``initial-size``, ``initial``). Measured: the first-layer
height over the design (median / min / max over the node columns), the worst growth error
(median over the columns of height(k + 1) / height(k), worst level) and the worst height
change of any layer cell, all along the undistorted columns; the quantiles (5/25/50/75/95
%) of the cell volumes (VTK's) and of the cells' mean edge lengths (the size a size field
prescribes) over the undistorted input's; invalid cells (hepsmooth's
validity / VTK's scaled Jacobian <= 0); min / mean quality against the target of the
mesh given to ``smooth_mesh`` (``hs.cell_targets(input, T)``) and the min against the
undistorted mesh's initial target (the design, the same measure for every row); seconds.
The default ``auto`` rows name the target it chose. ``--tmop PYTHON`` (a Python with
PyMFEM, ``benchmarks/tmop/README.md``) adds MFEM's TMOP on the graded box and the hex box
(metric 303 with ideal unit targets, 321 with ideal shape and given size, 321 with given
shape and size: the input's)::

    python benchmarks/targets.py [--quick] [--output FILE] [--tmop PYTHON] [--meshes a,b]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sections

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.generate import distort_interior, shortest_edges
from hepsmooth.testing import gmsh_meshes as gm

METHODS = ("getme", "getme-simultaneous", "laplace")
TARGETS = ("regular", "auto", "initial-size", "initial")
#: The TMOP settings run against each target: (metric, MFEM -tid).
TMOP_RUNS = {"regular": (303, 1), "initial-size": (321, 3), "initial": (321, 4)}  # "auto": none
TMOP_DRIVER = Path(__file__).resolve().parent / "tmop" / "driver.py"
TMOP_MESHES = ("graded box", "hex box")
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
PEER_TIMEOUT = 120
#: The node-column layout of each layered cell type: nodes 0..k-1 one face, k..2k-1 the
#: opposite one, node i across from node i + k (gmsh's extrusions).
HALF = {"wedge": 3, "hexahedron": 4}


@dataclass
class Spec:
    """A benchmark mesh: its builder's parameters (quick, full), and its layers."""

    name: str
    builder: str
    quick: dict[str, Any]
    full: dict[str, Any]
    layer_types: tuple[str, ...] = ()
    wall: str = ""  # "z0": the floor z = 0; "pipe": the wall r = radius

    def build(self, quick: bool) -> hs.Mesh:
        return gm.GENERATORS[self.builder](**(self.quick if quick else self.full))

    def design(self, quick: bool) -> np.ndarray | None:
        kw = self.quick if quick else self.full
        if not self.layer_types:
            return None
        return gm.layer_heights(kw["layers"], kw["thickness"], kw["growth"])


_PLATE = dict(layers=12, thickness=0.001 * (1.3**12 - 1) / 0.3, growth=1.3)
_LAYERS8 = dict(layers=8, thickness=0.1, growth=1.3)
SPECS = (
    Spec("plate", "extruded_tet_wedge", dict(h=0.2, **_PLATE), dict(h=0.1, **_PLATE),
         ("wedge",), "z0"),
    Spec("pipe", "extruded_cylinder_layers", dict(h=0.25, layers=5, thickness=0.1,
         growth=1.3), dict(h=0.15, layers=5, thickness=0.1, growth=1.3), ("wedge",), "pipe"),
    Spec("hex box", "hex_layer_box", dict(h=0.25, **_LAYERS8), dict(h=0.1, **_LAYERS8),
         ("hexahedron",), "z0"),
    Spec("hybrid", "layered_hybrid_box", dict(h=0.25, **_LAYERS8), dict(h=0.2, **_LAYERS8),
         ("hexahedron", "wedge"), "z0"),
    Spec("graded box", "graded_cube", dict(h_fine=0.045), dict(h_fine=0.03)),
    Spec("graded distance", "graded_cube", dict(h_fine=0.04, field="distance"),
         dict(h_fine=0.03, field="distance")),
)  # fmt: skip


# --- the target API (issue 25) ------------------------------------------------------------


def smooth(mesh: hs.Mesh, method: str, target: str, **more: Any) -> tuple[hs.Mesh, str]:
    """``smooth_mesh`` with ``target`` (and the keywords ``more``): the mesh and the target
    that ``info`` names (``"auto"`` resolved)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out, info = hs.smooth_mesh(mesh, method, target=target, return_info=True, **more)
    return out, info.target


def quality(mesh: hs.Mesh, reference: hs.Mesh, target: str) -> tuple[float, float, int]:
    """Min and mean quality of ``mesh``'s cells against the ``target`` of ``reference``'s
    cells, and hepsmooth's invalid count."""
    q = hs.cell_quality(mesh, energy=False, target=hs.cell_targets(reference, target))
    qs = np.concatenate([c.quality for c in q.values()])
    valid = np.concatenate([c.valid for c in q.values()])
    return float(qs.min()), float(qs.mean()), int((~valid).sum())


# --- independent measures -----------------------------------------------------------------


def vtk_volumes(mesh: hs.Mesh) -> np.ndarray:
    """VTK's volume of every fixed-node volume cell (pyvista's ``compute_cell_sizes``)."""
    import pyvista as pv

    from hepsmooth.io.vtk_types import vtk_id_of

    conn, types = [], []
    for t in ("tetra", "pyramid", "wedge", "hexahedron"):
        if t in mesh.cell_types:
            c = mesh.cells(t)
            conn.append(np.hstack([np.full((len(c), 1), c.shape[1]), c]).ravel())
            types.append(np.full(len(c), vtk_id_of(t), dtype=np.uint8))
    grid = pv.UnstructuredGrid(np.concatenate(conn), np.concatenate(types), mesh.points)
    return np.asarray(grid.compute_cell_sizes(length=False, area=False)["Volume"])


def vtk_nonpositive(mesh: hs.Mesh) -> int:
    from hepsmooth.testing.vtk_oracle import vtk_scaled_jacobian

    return int(sum((sj <= 0).sum() for sj in vtk_scaled_jacobian(mesh).values()))


@dataclass
class Columns:
    """The layer cells of one type, ``(columns, layers)`` cell indices from the wall up,
    each cell's wall-side and far-side node lists, and the unit column directions of the
    undistorted mesh (per cell and column edge)."""

    cell_type: str
    cells: np.ndarray
    near: np.ndarray
    far: np.ndarray
    direction: np.ndarray


def layer_columns(mesh: hs.Mesh, cell_type: str, wall: np.ndarray, layers: int) -> Columns:
    """Walk every column of ``cell_type`` cells from the ``wall`` nodes across opposite
    faces (node ``i`` across from ``i + k``), ``layers`` cells deep."""
    c = mesh.cells(cell_type)
    k = HALF[cell_type]
    by_face: dict[tuple[int, ...], list[int]] = {}
    for i, row in enumerate(c):
        for face in (row[:k], row[k:]):
            by_face.setdefault(tuple(sorted(face.tolist())), []).append(i)
    on_wall = np.zeros(mesh.num_points, dtype=bool)
    on_wall[wall] = True
    cols, nears, fars = [], [], []
    for i, row in enumerate(c):
        for flip in (False, True):
            near, far = (row[k:], row[:k]) if flip else (row[:k], row[k:])
            if not on_wall[near].all():
                continue
            col, ns, fs, j = [i], [near], [far], i
            while len(col) < layers:
                nxt = [a for a in by_face[tuple(sorted(fs[-1].tolist()))] if a != j]
                if not nxt:
                    break
                j = nxt[0]
                r = c[j]
                f = not np.array_equal(np.sort(r[:k]), np.sort(fs[-1]))
                # order the next cell's nodes as this one's far face, so columns line up
                nn, ff = (r[k:], r[:k]) if f else (r[:k], r[k:])
                order = [int(np.flatnonzero(nn == v)[0]) for v in fs[-1]]
                col.append(j)
                ns.append(nn[order])
                fs.append(ff[order])
            if len(col) == layers:
                cols.append(col)
                nears.append(ns)
                fars.append(fs)
    near, far = np.array(nears), np.array(fars)
    d = mesh.points[far] - mesh.points[near]
    return Columns(cell_type, np.array(cols), near, far,
                   d / np.linalg.norm(d, axis=-1, keepdims=True))  # fmt: skip


def wall_nodes(mesh: hs.Mesh, wall: str) -> np.ndarray:
    P = mesh.points
    if wall == "pipe":
        return np.flatnonzero(np.isclose(np.hypot(P[:, 0], P[:, 1]), 0.5, atol=1e-9))
    return np.flatnonzero(np.abs(P[:, 2]) < 1e-12)


def column_heights(mesh: hs.Mesh, cols: Columns) -> np.ndarray:
    """``(columns, layers)`` heights: the mean over a cell's column edges of the edge along
    the undistorted column direction."""
    d = mesh.points[cols.far] - mesh.points[cols.near]
    return np.einsum("clkx,clkx->clk", d, cols.direction).mean(axis=-1)


@dataclass
class Case:
    spec: Spec
    mesh: hs.Mesh  # the undistorted input
    design: np.ndarray | None
    columns: list[Columns]
    volumes: np.ndarray  # the undistorted input's quantiles
    sizes: np.ndarray  # the undistorted input's mean-edge quantiles

    @classmethod
    def of(cls, spec: Spec, quick: bool) -> Case:
        mesh = spec.build(quick)
        design = spec.design(quick)
        cols = []
        if design is not None:
            wall = wall_nodes(mesh, spec.wall)
            cols = [layer_columns(mesh, t, wall, len(design)) for t in spec.layer_types]
        return cls(spec, mesh, design, cols, np.quantile(vtk_volumes(mesh), QUANTILES),
                   np.quantile(mean_edges(mesh), QUANTILES))  # fmt: skip


def mean_edges(mesh: hs.Mesh) -> np.ndarray:
    """Each volume cell's mean edge length (its own edges, NumPy): the size a size field
    prescribes."""
    out = []
    for name in mesh.cell_types:
        if name not in CELL_TYPES:
            continue
        cells, e = mesh.cells(name), CELL_TYPES[name].edges
        P = mesh.points[cells]
        out.append(np.linalg.norm(P[:, e[:, 0]] - P[:, e[:, 1]], axis=-1).mean(axis=1))
    return np.concatenate(out)


def measure(case: Case, mesh: hs.Mesh, given: hs.Mesh, target: str) -> dict[str, Any]:
    """The row's numbers for ``mesh`` (smoothed from ``given``, or ``given`` itself)."""
    out: dict[str, Any] = {}
    if case.design is not None:
        H = np.concatenate([column_heights(mesh, c) for c in case.columns])
        G = case.design[1] / case.design[0]
        first = H[:, 0] / case.design[0]
        growth = np.median(H[:, 1:] / H[:, :-1], axis=0)
        out.update(first=(float(np.median(first)), float(first.min()), float(first.max())),
                   growth_error=float(np.abs(growth - G).max() / G),
                   height_error=float(np.abs(H / case.design - 1).max()))  # fmt: skip
    out["volumes"] = np.quantile(vtk_volumes(mesh), QUANTILES) / case.volumes
    out["sizes"] = np.quantile(mean_edges(mesh), QUANTILES) / case.sizes
    out["min_q"], out["mean_q"], out["invalid"] = quality(mesh, given, target)
    # against the undistorted input's initial target (the design), whatever the run's target
    out["design_q"] = quality(mesh, case.mesh, "initial")[0]
    out["vtk_invalid"] = vtk_nonpositive(mesh)
    return out


HEADER = ("mesh", "input", "method", "target", "first / design: median / min / max",
          "worst growth error", "worst height change", "volume quantiles / input's (5-95 %)",
          "mean-edge quantiles / input's (5-95 %)", "invalid (ours / VTK)",
          "min / mean q vs target", "min q vs design (its initial target)", "s")  # fmt: skip


def row(mesh: str, label: str, method: str, target: str, m: dict[str, Any],
        seconds: float | None) -> list[str]:  # fmt: skip
    layers = ["—", "—", "—"]
    if "first" in m:
        first = " / ".join(f"{x:.3f}" for x in m["first"])
        layers = [first, f"{100 * m['growth_error']:.1f} %", f"{100 * m['height_error']:.1f} %"]
    return [mesh, label, method, target, *layers, " ".join(f"{x:.3f}" for x in m["volumes"]),
            " ".join(f"{x:.3f}" for x in m["sizes"]), f"{m['invalid']} / {m['vtk_invalid']}",
            f"{m['min_q']:.3f} / {m['mean_q']:.3f}",
            f"{m['design_q']:.3f}", "—" if seconds is None else f"{seconds:.2f}"]  # fmt: skip


# --- MFEM TMOP ----------------------------------------------------------------------------


def tmop_run(mesh: hs.Mesh, python: Path, target: str, folder: Path) -> tuple[Any, dict]:
    """MFEM's TMOP (``tmop/driver.py`` run by ``python``) with the settings of ``target``
    (TMOP_RUNS), the skin held; returns (the mesh after or None, the driver's JSON)."""
    from untangling import write_legacy_vtk

    metric, tid = TMOP_RUNS[target]
    src, dst = folder / "tmop.vtk", folder / "tmop.npy"
    write_legacy_vtk(src, mesh)
    dst.unlink(missing_ok=True)
    cmd = [str(python), str(TMOP_DRIVER), "--no-fd", "--metric", str(metric), "--target-id",
           str(tid), "--time-limit", str(PEER_TIMEOUT), str(src), str(dst)]  # fmt: skip
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=2 * PEER_TIMEOUT,
                           check=False)  # fmt: skip
        r = json.loads(p.stdout.strip().splitlines()[-1])
    except subprocess.TimeoutExpired:
        return None, {"error": "timed out (killed)"}
    except (json.JSONDecodeError, IndexError):
        return None, {"error": (p.stderr.strip().splitlines() or ["no output"])[-1][:80]}
    if r.get("error") or not dst.exists():
        return None, r
    return mesh.with_points(np.load(dst)), r


# --- the table ----------------------------------------------------------------------------


def noisy(mesh: hs.Mesh) -> hs.Mesh:
    return distort_interior(mesh, 0.3, seed=3, edge=shortest_edges(mesh))


def results(quick: bool = False, meshes: tuple[str, ...] | None = None,
            tmop: Path | None = None, record: dict | None = None) -> list[list[str]]:  # fmt: skip
    """Every row: per mesh and input, the input itself, then each method and target;
    ``record``, if given, gets each row's numbers by ``(mesh, input, method, target)``
    (the target as the row names it: ``"auto"`` for the default)."""
    methods = METHODS[:1] if quick else METHODS
    rows = []
    with tempfile.TemporaryDirectory(prefix="hepsmooth-targets-") as tmp:
        for spec in SPECS:
            if meshes and spec.name not in meshes:
                continue
            case = Case.of(spec, quick)
            smooth(case.mesh, "getme", "regular")  # compile this cell-type mix first
            for label, given in (("undistorted", case.mesh), ("noisy", noisy(case.mesh))):
                m = measure(case, given, given, "regular")
                rows.append(row(spec.name, label, "input", "regular", m, None))
                if record is not None:
                    record[spec.name, label, "input", "regular"] = m
                    record[spec.name, label, "input", "initial"] = measure(case, given, given,
                                                                           "initial")  # fmt: skip
                for method in methods:
                    for target in TARGETS:
                        try:
                            (out, named), s = sections.timed(lambda g=given, a=method, t=target:
                                                             smooth(g, a, t))  # fmt: skip
                        except Exception as exc:  # one failed run is a row, not the end
                            print(f"{spec.name} {label} {method} {target}: {exc}",
                                  file=sys.stderr)  # fmt: skip
                            rows.append([spec.name, label, method, target,
                                         f"error: {type(exc).__name__}", *["—"] * 8])  # fmt: skip
                            continue
                        m = measure(case, out, given, target)
                        if record is not None:
                            record[spec.name, label, method, target] = m
                        named = f"auto → {named}" if target == "auto" else named
                        rows.append(row(spec.name, label, method, named, m, s))
                if spec.name in SEAMED:  # its seams slide, not held
                    (out, named), s = sections.timed(lambda g=given: smooth(
                        g, "getme", "auto", interfaces="slide"))  # fmt: skip
                    m = measure(case, out, given, "auto")
                    if record is not None:
                        record[spec.name, label, "getme --interfaces slide", "auto"] = m
                    rows.append(row(spec.name, label, "getme --interfaces slide",
                                    f"auto → {named}", m, s))  # fmt: skip
                if tmop is None or spec.name not in TMOP_MESHES:
                    continue
                for target in TMOP_RUNS:
                    out, r = tmop_run(given, tmop, target, Path(tmp))
                    metric, tid = TMOP_RUNS[target]
                    name = f"TMOP {metric}, tid {tid}"
                    if out is None:
                        print(f"TMOP {spec.name} {label} {target}: {r.get('error')}",
                              file=sys.stderr)  # fmt: skip
                        continue
                    m = measure(case, out, given, target)
                    rows.append(row(spec.name, label, name, target, m, r["seconds"]))
    return rows


LAYERED = ("plate", "pipe", "hex box", "hybrid")
#: Meshes whose layers gmsh built as several volumes (``extrudeBoundaryLayer`` per wall
#: surface, the hybrid box's two halves): without physical groups their seams through the
#: layers are region interfaces, held by default, where the noise put them.
SEAMED = ("pipe", "hybrid")
GRADED = ("graded box", "graded distance")


def targets_section(cfg: object = None) -> sections.Section:
    """The table and the goals of issue 25 (``compare.py --sections targets``): the default
    (``auto``) ``getme`` on every mesh; TMOP with ``$TMOP_PYTHON`` (a Python with PyMFEM,
    as for the untangling section)."""
    quick = bool(getattr(cfg, "quick", False))
    record: dict = {}
    tmop = os.environ.get("TMOP_PYTHON")
    found = results(quick, None, Path(tmop) if tmop else None, record)
    sec = sections.Section("Targets (issue 25)")
    intro = __doc__.split("::")[0].split("\n\n")[1:]  # the meshes and what is measured
    sec.lines += [*(line for par in intro for line in (*par.splitlines(), "")), ""]
    sec.lines += sections.table(HEADER, found)

    def worst(names, key, fn, method="getme"):
        found = [record[n, key[0], method, key[1]] for n in names
                 if (n, key[0], method, key[1]) in record]  # fmt: skip
        return max(fn(m) for m in found) if found else None  # fmt: skip

    first = lambda m: max(abs(x - 1) for x in m["first"])  # noqa: E731
    vol = lambda m: float(np.abs(m["volumes"] - 1).max())  # noqa: E731
    size = lambda m: float(np.abs(m["sizes"] - 1).max())  # noqa: E731
    names = [n for n in LAYERED if (n, "noisy", "getme", "auto") in record]
    graded = [n for n in GRADED if (n, "noisy", "getme", "auto") in record]
    gain = [record[n, "noisy", "getme", "auto"]["min_q"]
            / record[n, "noisy", "input", "initial"]["min_q"] for n in names + graded]  # fmt: skip
    vs_regular = [record[n, "noisy", "getme", "auto"]["design_q"]
                  / record[n, "noisy", "getme", "regular"]["design_q"]
                  for n in graded]  # fmt: skip
    sec.goals += [
        sections.Goal("layered meshes, noisy, getme (auto): worst first-layer height error",
                      worst(names, ("noisy", "auto"), first), "<=", 0.05),
        sections.Goal("layered meshes, noisy, getme (auto): worst growth error",
                      worst(names, ("noisy", "auto"), lambda m: m["growth_error"]), "<=", 0.02),
        sections.Goal("seamed layered meshes (pipe, hybrid), noisy, getme (auto) with "
                      "--interfaces slide: worst first-layer height error",
                      worst(SEAMED, ("noisy", "auto"), first, "getme --interfaces slide"),
                      "<=", 0.05),
        sections.Goal("seamed layered meshes, noisy, getme (auto) with --interfaces slide: "
                      "worst growth error",
                      worst(SEAMED, ("noisy", "auto"), lambda m: m["growth_error"],
                            "getme --interfaces slide"), "<=", 0.02),
        sections.Goal("layered meshes, undistorted, getme (auto): worst layer height change",
                      worst(names, ("undistorted", "auto"), lambda m: m["height_error"]), "<=",
                      0.01),
        sections.Goal("every mesh, noisy, getme (auto): min q vs target after / before",
                      min(gain) if gain else None, ">=", 1.0),
        sections.Goal("graded tets, noisy, getme (auto): worst volume-quantile change",
                      worst(graded, ("noisy", "auto"), vol), "<=", 0.05),
        sections.Goal("graded tets, undistorted, getme (auto): worst volume-quantile change",
                      worst(graded, ("undistorted", "auto"), vol), "<=", 0.01),
        sections.Goal("graded tets, noisy, getme (auto): worst mean-edge-quantile change "
                      "(not a goal of the issue; the size a size field prescribes)",
                      worst(graded, ("noisy", "auto"), size), "<=", 0.05),
        sections.Goal("graded tets, noisy, getme: min q vs design, auto / regular",
                      min(vs_regular) if vs_regular else None, ">=", 1.0),
    ]  # fmt: skip
    return sec


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="coarse meshes, getme only (smoke)")
    p.add_argument("--output", help="write the table here (default: stdout)")
    p.add_argument("--tmop", type=Path, help="a Python with PyMFEM (benchmarks/tmop)")
    p.add_argument("--meshes", help="comma-separated mesh names (default: all)")
    args = p.parse_args(argv)
    meshes = tuple(args.meshes.split(",")) if args.meshes else None
    rows = results(args.quick, meshes, args.tmop)
    sections.emit("\n".join(sections.table(HEADER, rows)) + "\n", args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

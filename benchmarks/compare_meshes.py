"""Mesh sections of the comparison report: GETMe iteration, VTU I/O, smoothers, optimum.

Each ``*_section(cfg)`` measures in one run and returns a :class:`sections.Section`;
``cfg`` is ``compare.py``'s :class:`compare.Config`. External tools come from
``peers.py``; a tool that is not installed gives a "not installed" row.
"""

from __future__ import annotations

import contextlib
import functools
import io
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import peers
import plots
import workloads
from element_ratios import best_of
from sections import Goal, Section, fmt, ratio_text, table, timed
from workloads import free_nodes, vtk_read, vtk_write

import hepsmooth as hs
from hepsmooth.mesh.arrays import mesh_arrays
from hepsmooth.mesh.loops import MeshState
from hepsmooth.testing import reference_mesh as rm

#: GETMe step of the mesh iteration benchmark (``smooth_mesh``'s default).
SIGMA = 0.5
#: hepsmooth's mesh smoothing methods in the comparisons.
HS_METHODS = ("getme", "getme-simultaneous", "laplace")


# -- one GETMe iteration vs its NumPy reference ---------------------------------------------


def getme_iteration_times(mesh: hs.Mesh, repeat: int, with_reference: bool) -> tuple:
    """Seconds of one GETMe simultaneous iteration (hepsmooth kernels, NumPy reference)."""
    free = free_nodes(mesh)
    state = MeshState(mesh_arrays(mesh), mesh.points, free)
    state.getme_step(SIGMA, 1.0, 0.0)  # compile / warm up

    def kernel():
        state.P[...] = mesh.points
        state.evaluate()
        state.getme_step(SIGMA, 1.0, 0.0)

    cells = rm.mesh_cells(mesh)

    def reference():
        rm.getme_iteration(mesh.points, cells, free, SIGMA)

    k = max(1, repeat // 2) if with_reference else repeat
    funcs = {"kernel": (kernel, k), **({"numpy": (reference, k)} if with_reference else {})}
    t = best_of(funcs, 0.0)
    return t["kernel"], t.get("numpy", math.nan)


def iteration_section(cfg) -> Section:
    """One GETMe simultaneous iteration vs the NumPy reference, on honeycombs of N cells, in
    float64 and (the same coordinates rounded) float32."""
    rows, ratios, widths = [], [], []
    for n in cfg.mesh_sizes:
        mesh = workloads.honeycomb_of(n)
        t, t_ref = getme_iteration_times(mesh, cfg.k_mesh, True)
        t32, _ = getme_iteration_times(mesh.with_points(mesh.points.astype(np.float32)),
                                       cfg.k_mesh, False)  # fmt: skip
        ratios.append(t_ref / t)
        widths.append(t / t32)
        rows.append([mesh.num_cells, fmt(t * 1e3), fmt(t_ref * 1e3, 0), fmt(t_ref / t, 1),
                     fmt(t32 * 1e3), fmt(t / t32)])  # fmt: skip
    sec = Section("GETMe mesh iteration vs a NumPy reference")
    HEADER = ["cells", "hepsmooth [ms]", "NumPy [ms]", "NumPy / hepsmooth", "float32 [ms]",
              "float64 / float32"]  # fmt: skip
    sec.lines += [
        "One GETMe simultaneous iteration (docs/spec.md §4 steps 1-3: transform every cell by its "
        f"decomposition GETMe, σ = {SIGMA}, average at the nodes, reset nodes of invalid cells; "
        "with the quality evaluation it needs) on distorted honeycombs (heptahedra + pyramids), "
        f"boundary fixed, {cfg.threads} numba threads. Reference: the same iteration in plain "
        "NumPy (`hepsmooth.testing.reference_mesh.getme_iteration`, vectorized over cells). "
        "float32: the same mesh with float32 points, which `Mesh` keeps and the passes compute "
        "in (the connectivity, the weights and the qualities stay 64-bit).",
        "",
        *table(HEADER, rows, "rrrrrr"),
        "",
        f"float64 / float32, smallest over sizes: {fmt(min(widths))}.",
    ]
    sec.goals.append(
        Goal(
            "GETMe mesh iteration: NumPy / hepsmooth (smallest over sizes)",
            min(ratios),
            ">=",
            30.0,
            "the cells' gather through the connectivity and the node averaging are "
            "memory-bound (docs/simd.md)",
        )
    )
    return sec


# -- VTU read + write -------------------------------------------------------------------------


def _meshio_roundtrip(path: Path, out: Path) -> Callable[[], object] | str:
    """meshio's read + write of ``path``, or why meshio cannot (a one-line reason)."""
    import meshio

    said = io.StringIO()
    try:
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio prints its ReadError, then sys.exit(1)
        reason = said.getvalue().strip().splitlines() or [f"{type(exc).__name__}: {exc}"]
        return f"cannot read it: {reason[0][:100]}"
    return lambda: meshio.write(out, meshio.read(path), binary=True, compression="zlib")


def io_times(mesh: hs.Mesh, repeat: int) -> dict[str, float | str]:
    """Write + read of the same VTU file: hepsmooth, VTK, pyvista, meshio (seconds or reason)."""
    import pyvista as pv

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = tmp / "mesh.vtu"
        hs.write(path, mesh)
        fns = {
            "hepsmooth": lambda: hs.write(tmp / "hs.vtu", hs.read(path)),
            "VTK": lambda: vtk_write(vtk_read(path), tmp / "vtk.vtu"),
            "pyvista": lambda: pv.read(str(path)).save(str(tmp / "pv.vtu")),
        }
        result: dict[str, float | str] = {}
        meshio_fn = _meshio_roundtrip(path, tmp / "meshio.vtu")
        if isinstance(meshio_fn, str):
            result["meshio"] = meshio_fn
        else:
            fns["meshio"] = meshio_fn
        result.update(best_of({name: (fn, repeat) for name, fn in fns.items()}, 0.0))
    return result


def io_section(cfg, box: hs.Mesh | None) -> Section:
    """VTU write + read: hepsmooth vs VTK's own reader/writer vs pyvista vs meshio."""
    meshes = [
        (f"honeycomb, {m.num_cells} cells", m) for m in map(workloads.honeycomb_of, cfg.io_sizes)
    ]
    if box is not None:
        meshes.append((f"tet box (gmsh), {box.num_cells} cells", box))
    rows, ratios, notes = [], [], []
    for label, mesh in meshes:
        t = io_times(mesh, max(cfg.k_mesh, cfg.k_io))
        ratios.append(t["hepsmooth"] / t["VTK"])
        row = [label]
        for tool in ("hepsmooth", "VTK", "pyvista", "meshio"):
            value = t[tool]
            if isinstance(value, str):
                notes.append(f"meshio on the {label.split(',')[0]} file: {value}")
                row.append("—")
            else:
                row.append(fmt(value * 1e3, 1))
        rows.append([*row, fmt(ratios[-1])])
    sec = Section("VTU write + read vs VTK, pyvista, meshio")
    sec.lines += [
        "The same file written by hepsmooth (heptahedra as VTK polyhedra, zlib level 1), then "
        "for each tool: read it and write it back. VTK's writer at zlib level 1 like "
        "hepsmooth's (VTK's default level 5 is about 3x slower to write); meshio binary + "
        "zlib. Best of repetitions; times in ms.",
        "",
        *table(
            ["mesh", "hepsmooth", "VTK", "pyvista", "meshio", "hepsmooth / VTK"], rows, "lrrrrr"
        ),
        "",
        *[f"- {n}" for n in dict.fromkeys(notes)],
    ]
    sec.goals.append(
        Goal("VTU read+write: hepsmooth / VTK (largest over meshes)", max(ratios), "<=", 1.25)
    )
    return sec


# -- smoothers side by side -------------------------------------------------------------------


@dataclass
class MeshResult:
    """Quality of one tool's output (hepsmooth's normalized quality for every tool)."""

    tool: str
    cells: int
    invalid: int
    min: float
    mean: float
    seconds: float
    note: str = ""

    def row(self, base_seconds: float | None = None) -> list[str]:
        rel = "—" if base_seconds is None else ratio_text(self.seconds / base_seconds)
        return [
            self.tool,
            str(self.cells),
            str(self.invalid),
            fmt(self.min, 4),
            fmt(self.mean, 4),
            fmt(self.seconds, 3),
            rel,
            self.note,
        ]


def quality_of(tool: str, mesh: hs.Mesh, seconds: float, note: str = "") -> MeshResult:
    """hepsmooth's cell quality of ``mesh`` (all types together)."""
    per_type = hs.cell_quality(mesh, energy=False).values()
    s = hs.TypeStats.of(
        np.concatenate([c.quality for c in per_type]), np.concatenate([c.valid for c in per_type])
    )
    return MeshResult(tool, s.count, s.invalid, s.min, s.mean, seconds, note)


def hepsmooth_results(mesh: hs.Mesh) -> list[MeshResult]:
    """``smooth_mesh`` with each of :data:`HS_METHODS` (kernels already compiled)."""
    results = []
    for method in HS_METHODS:
        (out, report), t = timed(lambda m=method: hs.smooth_mesh(mesh, m, return_info=True))
        note = f"{report.iterations} it." + (
            f" + {report.sequential_steps} seq. steps" if report.sequential_steps else ""
        )
        results.append(quality_of(f"hepsmooth {method}", out, t, note))
    return results


def tet_mesh(points: np.ndarray, tets: np.ndarray) -> hs.Mesh:
    return hs.Mesh(points, [hs.CellBlock("tetra", tets)])


def peer_results(h: float, points: np.ndarray, tets: np.ndarray) -> list[MeshResult]:
    """gmsh's optimizers and Mmg (optimization only) on the distorted box; missing ones noted."""
    runs = {
        peers.gmsh_label(m): lambda m=m: peers.gmsh_optimize(h, points, m)
        for m in peers.GMSH_METHODS
    }
    runs["Mmg -optim -noinsert -noswap"] = lambda: peers.mmg_optimize(points, tets, swaps=False)
    runs["Mmg -optim -noinsert (swaps)"] = lambda: peers.mmg_optimize(points, tets, swaps=True)
    results = []
    for tool, run in runs.items():
        try:
            P, T, seconds = run()
        except ImportError as exc:
            results.append(
                MeshResult(tool, 0, 0, math.nan, math.nan, math.nan, f"not installed ({exc.name})")
            )
            continue
        same = T.shape == tets.shape and np.array_equal(np.sort(T, 1), np.sort(tets, 1))
        results.append(
            quality_of(tool, tet_mesh(P, T), seconds, "" if same else "topology changed")
        )
    return results


def _results_lines(results: list[MeshResult], base: str) -> list[str]:
    base_s = next((r.seconds for r in results if r.tool == base), None)
    return table(
        ["tool", "cells", "invalid", "min q", "mean q", "time [s]", f"time / {base}", "note"],
        [r.row(base_s) for r in results],
        "lrrrrrrl",
    )


def smoothers_section(cfg, box: tuple[float, np.ndarray, np.ndarray] | None) -> Section:
    """Honeycomb samples and the distorted gmsh box: hepsmooth vs gmsh, Mmg, smart Laplacian."""
    sec = Section("Mesh smoothing side by side")
    sec.lines += [
        "Final quality of every tool's output computed by the same code "
        "(`hepsmooth.cell_quality`, docs/spec.md §4.2: the mean ratio for tets, the BDAMe "
        "mean ratio / its best value for heptahedra, the corner quality for square pyramids "
        "— so the honeycombs' pyramids score lower than under the decomposition measure of "
        "earlier reports), invalid = cells with a non-positive decomposition tet "
        "or corner, wall time of the smoothing call only (no I/O, no mesh generation). "
        "Boundary nodes fixed for hepsmooth; the peers keep the cube's surface (see notes). "
        "hepsmooth's methods: `getme` = simultaneous then sequential, `laplace` = smart "
        "Laplacian (a node moves only if its cells stay valid and improve).",
        "",
    ]
    warm_up_mesh_kernels()
    for label, mesh in honeycomb_inputs(cfg):
        results = [quality_of("input", mesh, math.nan), *hepsmooth_results(mesh)]
        sec.lines += [
            f"### {label}",
            "",
            *_results_lines(results, "hepsmooth getme"),
            "",
            "gmsh and Mmg have no heptahedra (7-node polyhedra): only hepsmooth's "
            "methods run here.",
            "",
        ]
    if box is None:
        sec.lines.append("Tet box: gmsh is not installed, so no tetrahedral mesh was generated.")
        return sec
    h, points, tets = box
    mesh = tet_mesh(points, tets)
    results = [quality_of("input", mesh, math.nan), *hepsmooth_results(mesh)]
    results += peer_results(h, points, tets)
    sec.lines += [
        f"### Distorted tet box (gmsh, h = {h}, {len(tets)} tets)",
        "",
        *_results_lines(results, "hepsmooth getme"),
        "",
        *peers.NOTES,
    ]
    sec.figures.append(
        plots.mesh_quality(
            cfg.figures,
            "bench_box_smoothers.png",
            f"distorted unit cube, {len(tets)} tets",
            results,
        )
    )
    sec.lines += ["", f"![box smoothers]({cfg.figure_link(sec.figures[-1])})"]
    return sec


def honeycomb_inputs(cfg) -> list[tuple[str, hs.Mesh]]:
    """The shipped sample and a more strongly distorted honeycomb of the same size."""
    sample = Path(__file__).resolve().parent.parent / "data" / "honeycomb_distorted.vtu"
    return [
        (f"Shipped sample `data/{sample.name}`", hs.read(sample)),
        ("Honeycomb 6×6×4, distortion 0.5", hs.honeycomb(6, 6, 4, distort=0.5, seed=1)),
    ][: cfg.honeycombs]


@functools.cache
def distorted_box(h: float, amount: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """gmsh's unit cube of tet size ``h``, interior distorted (``peers.distort``): made
    once per run, shared by the I/O, smoother and ceiling sections."""
    points, tets = peers.box_tet_mesh(h)
    points = peers.distort(points, tets, amount, seed=seed)
    points.flags.writeable = tets.flags.writeable = False  # shared: nobody may change them
    return points, tets


@functools.cache
def warm_up_mesh_kernels() -> None:
    """Compile (or load) the mesh kernels of every method on a tiny mesh: not timed (once)."""
    small = hs.honeycomb(2, 2, 2, distort=0.2, seed=0)
    tets = tet_mesh(*peers.box_tet_mesh(0.5)) if peers.have("gmsh") else None
    for mesh in (small, tets):
        for method in HS_METHODS if mesh is not None else ():
            hs.smooth_mesh(mesh, method, **({} if method == "getme" else {"max_iter": 2}))


# -- the quality ceiling ----------------------------------------------------------------------


def optimum_section(cfg) -> Section:
    """SciPy L-BFGS maximum of the mean mean-ratio vs GETMe on distorted tet boxes."""
    sec = Section("Quality ceiling: global optimization vs GETMe")
    if not (peers.have("gmsh") and peers.have("scipy")):
        sec.lines.append("Not measured: needs gmsh and scipy (`pip install -e '.[test]'`).")
        sec.goals.append(Goal("GETMe mean / optimum mean", None, ">=", 0.98))
        return sec
    sec.lines += [
        "Distorted unit cubes (gmsh, interior nodes moved by up to "
        f"{cfg.distort} × their shortest edge, valid). The ceiling: SciPy's L-BFGS-B "
        "maximizing the mean over tets of the mean ratio over all interior node coordinates "
        "at once (analytic gradient, boundary fixed, to a projected gradient of 1e-9) — the "
        "objective GETMe simultaneous raises without computing a gradient.",
        "",
    ]
    warm_up_mesh_kernels()
    for h in cfg.optimum_h:
        lines, goals = _optimum_case(cfg, h)
        sec.lines += lines
        sec.goals += goals
    return sec


def _optimum_case(cfg, h: float) -> tuple[list[str], list[Goal]]:
    points, tets = distorted_box(h, cfg.distort, cfg.seed)
    mesh = tet_mesh(points, tets)
    opt_points, info = peers.global_optimum(points, tets, free_nodes(mesh))
    opt = quality_of(
        "SciPy L-BFGS-B: max mean q",
        tet_mesh(opt_points, tets),
        info["seconds"],
        f"{info['iterations']} it., {info['evaluations']} evaluations",
    )
    results = [quality_of("input", mesh, math.nan), opt, *hepsmooth_results(mesh)]
    sim = next(r for r in results if r.tool == "hepsmooth getme-simultaneous")
    lines = [
        f"### h = {h}, {len(tets)} tets",
        "",
        *_results_lines(results, "SciPy L-BFGS-B: max mean q"),
        "",
        f"- GETMe simultaneous reaches {sim.mean / opt.mean:.2%} of the optimum's mean quality "
        f"in {sim.seconds / opt.seconds:.1%} of its time.",
        f"- L-BFGS-B itself first reaches GETMe simultaneous's mean ({sim.mean:.4f}) after "
        f"{_time_to_reach(info['history'], sim.mean)}; L-BFGS stopped with `{info['message']}`.",
        "",
    ]
    goals = [
        Goal(
            f"GETMe simultaneous mean q / optimum mean q ({len(tets)} tets)",
            sim.mean / opt.mean,
            ">=",
            0.98,
        ),
        Goal(
            f"GETMe simultaneous time / optimum time ({len(tets)} tets)",
            sim.seconds / opt.seconds,
            "<=",
            0.1,
        ),
    ]
    return lines, goals


def _time_to_reach(history: list[tuple[float, float]], mean: float) -> str:
    """When the optimizer's history first reaches ``mean`` (text)."""
    for i, (seconds, value) in enumerate(history, 1):
        if value >= mean:
            return f"{seconds:.3f} s ({i} iterations)"
    return "never"

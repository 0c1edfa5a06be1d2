"""Untangling: tangled meshes made by real tools, hepsmooth's default against the peers.

The suite (every mesh written and read back through a file, as a user's would be):

* gmsh meshes (``hepsmooth.testing.gmsh_meshes``) tangled by pushing free nodes through
  a neighbour (``push`` times the way to it): hexahedra of an OCC sphere, tets of an OCC
  sphere, a hex/pyramid/tet box (inverted pyramids), a tet/wedge extrusion, the median
  dual of a tet sphere (general polyhedra); a wedge boundary layer whose first layer is
  folded (its nodes pushed through the wall);
* the field's public tangled meshes (Mesquite's ``meshFiles/3D/vtk/*/tangled``) when a
  folder holding them is given (``--mesquite-meshes DIR`` or ``MESQUITE_MESHES``);
* morphing: a ball in a box moved by a fraction of its local cell size and turned 15°.

Every result is counted by the independent NumPy corner/decomposition reference
(``hepsmooth.testing.reference_mesh``) and VTK's scaled Jacobian. Peers: gmsh's
``UntangleMeshGeometry`` (tets and hexahedra only), alone and followed by gmsh's optimizers
(``GMSH_OPTIMIZERS``), in a process of its own; Mesquite's UntangleWrapper (beta, size,
shape-size) when its driver is built (``benchmarks/mesquite/build.sh``; ``--mesquite
DRIVER`` or ``MESQUITE_DRIVER``); MFEM's TMOP (metric 313; not polyhedra) when a Python
with PyMFEM is given (``benchmarks/tmop/README.md``; ``--tmop PYTHON`` or
``TMOP_PYTHON``). A candidate untangler is measured too: GETMe simultaneous without the
invalid-cell reset ("basic GETMe", docs/decisions.md)::

    python benchmarks/untangling.py [--quick] [--mesquite-meshes DIR] [--mesquite DRIVER]
                                    [--tmop PYTHON]

Also a section of ``compare.py`` (``--sections untangling``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import peers
from sections import Goal, Section, fmt, section_main, table

import hepsmooth as hs
from hepsmooth.elements.cells import is_volume
from hepsmooth.io.vtk_types import vtk_id_of
from hepsmooth.mesh.arrays import mesh_arrays
from hepsmooth.mesh.constraints import node_roles
from hepsmooth.mesh.smoothing import TangledMeshError, smooth_mesh
from hepsmooth.testing import gmsh_meshes as gm
from hepsmooth.testing import reference_mesh as rm

MESQUITE_FILES = ("hex_5_tangled.vtk", "tet_4_tangled.vtk", "mixed-hex-pyr-tet.vtk",
                  "pave1.e.vtk", "pave2.e.vtk", "pave3.e.vtk", "pave_cyl.e.vtk")  # fmt: skip
MESQUITE_MODES = ("untangle-beta", "untangle-size", "untangle-shape-size")
#: Seconds a peer may take on one mesh.
PEER_TIMEOUT = 60
#: gmsh's optimizers run after its untangler, in order (``gmsh.model.mesh.optimize``):
#: the default tet optimizer (it acts only on tets below ``Mesh.OptimizeThreshold``, 0.3),
#: then the node relocation (tets, pyramids, wedges, hexahedra). "Netgen" is not among them:
#: on a mesh read from a file it does nothing, or with ``force=True`` it crashes gmsh 4.15
#: (segfault) or, after ``createTopology``, leaves a second overlapping mesh.
GMSH_OPTIMIZERS = ("", "Relocate3D")
#: The gmsh peer in its own process (a crash or a run past its limit cannot take the
#: benchmark with it): the untangler, then GMSH_OPTIMIZERS; one JSON line of seconds and
#: one mesh file after each stage. A file with volume cells only (Mesquite's meshes) gives
#: gmsh one volume entity holding every node, and then its untangler and optimizers move
#: the skin too (up to 11 units on tet_4_tangled.vtk, 3 on pave2.e.vtk): there
#: ``createTopology`` first makes the boundary surface, whose nodes gmsh then holds (to
#: 6e-16, the file's round trip), as the other untanglers hold them.
GMSH_WORKER = """
import json, sys, time, gmsh
from hepsmooth.testing import gmsh_meshes as gm
src, dst, methods = sys.argv[1], sys.argv[2], sys.argv[3:]
with gm.gmsh_model("untangle"):
    gmsh.open(src)
    if not gmsh.model.getEntities(2):
        gmsh.model.mesh.createTopology()
        print(json.dumps({"topology": True}), flush=True)
    for i, method in enumerate(["UntangleMeshGeometry", *methods]):
        t0 = time.perf_counter()
        gmsh.model.mesh.optimize(method)
        seconds = time.perf_counter() - t0
        gmsh.write(f"{dst}.{i}.msh")
        print(json.dumps({"method": method, "seconds": seconds}), flush=True)
"""
#: The TMOP driver (run by the Python of a virtual environment with PyMFEM).
TMOP_DRIVER = Path(__file__).resolve().parent / "tmop" / "driver.py"


def free_nodes(mesh: hs.Mesh) -> np.ndarray:
    return ~node_roles(mesh, measured=mesh_arrays(mesh).global_ids).fixed


def tangled(mesh: hs.Mesh, count: int, seed: int, push: float = 1.6) -> hs.Mesh:
    """``count`` free nodes each pushed ``push`` times the way to an edge neighbour."""
    rng = np.random.default_rng(seed)
    nn_ptr, nn_idx = mesh_arrays(mesh).neighbours
    P = mesh.points.copy()
    for i in rng.choice(np.flatnonzero(free_nodes(mesh)), count, replace=False):
        j = nn_idx[rng.integers(nn_ptr[i], nn_ptr[i + 1])]
        P[i] += push * (P[j] - P[i])
    return mesh.with_points(P)


def folded_layer(h: float) -> hs.Mesh:
    """A tet/wedge extrusion whose first wedge layer is folded: the nodes of its top face
    (not on the box's sides) pushed below the wall z = 0."""
    mesh = gm.extruded_tet_wedge(h=h, layers=3, thickness=0.06)
    P = mesh.points.copy()
    z = P[:, 2]
    first = np.isclose(z, 0.02, atol=1e-9) & free_nodes(mesh)
    rng = np.random.default_rng(3)
    pick = rng.choice(np.flatnonzero(first), max(1, first.sum() // 5), replace=False)
    P[pick, 2] = -0.01
    return mesh.with_points(P)


def dual_of_sphere(h: float) -> hs.Mesh:
    from hepsmooth.mesh.dual import median_dual

    tets = gm.tet_sphere(h=h)
    return median_dual(tets.points, tets.cells("tetra"))


def invalid_by_reference(mesh: hs.Mesh) -> int:
    cells = rm.mesh_cells(mesh).items()
    return sum(int((~rm.quality(mesh.points[c], t)[1]).sum()) for t, c in cells)


def vtk_nonpositive(mesh: hs.Mesh) -> int | None:
    """Cells whose VTK scaled Jacobian is <= 0 (the fixed-node types VTK measures)."""
    from hepsmooth.testing.vtk_oracle import vtk_scaled_jacobian

    return int(sum((sj <= 0).sum() for sj in vtk_scaled_jacobian(mesh).values()))


def min_quality(mesh: hs.Mesh) -> tuple[float, float | None]:
    """The smallest cell quality of ``mesh`` by two measures: hepsmooth's normalized quality
    (``hs.cell_quality``, the "all" minimum that ``smooth_mesh``'s info reports) and VTK's
    scaled Jacobian (of the fixed-node types; None when the mesh has none)."""
    from hepsmooth.mesh.results import TypeStats
    from hepsmooth.testing.vtk_oracle import vtk_scaled_jacobian

    per_type = hs.cell_quality(mesh, energy=False).values()
    q = TypeStats.of(np.concatenate([c.quality for c in per_type]),
                     np.concatenate([c.valid for c in per_type])).min  # fmt: skip
    sj = [v.min() for v in vtk_scaled_jacobian(mesh).values() if len(v)]
    return q, (float(min(sj)) if sj else None)


@dataclass
class Case:
    name: str
    mesh: hs.Mesh
    what: str
    rows: list[list[Any]] = field(default_factory=list)

    @property
    def types(self) -> str:
        counts = {}
        for b in self.mesh.blocks:
            if b.type in hs.elements.cells.CELL_TYPES or b.faces is not None:
                counts[b.type] = counts.get(b.type, 0) + len(b)
        return ", ".join(f"{n} {t}" for t, n in counts.items())


def suite(quick: bool, mesquite_meshes: Path | None) -> list[Case]:
    s = 0.7 if quick else 1.0  # mesh sizes grow with 1/s
    cases = [
        Case("hex sphere", tangled(gm.hex_sphere(h=0.5 / s), 12, 1), "gmsh OCC sphere, hexahedra"),
        Case("tet sphere", tangled(gm.tet_sphere(h=0.15 / s), 20, 1), "gmsh OCC sphere, tets"),
        Case("hybrid box", tangled(gm.hybrid_box(h=0.15 / s), 20, 1), "gmsh hex/pyramid/tet box"),
        Case(
            "tet/wedge",
            tangled(gm.extruded_tet_wedge(h=0.12 / s), 20, 1),
            "gmsh extrusion, wedges under tets",
        ),
        Case("folded layer", folded_layer(0.12 / s), "wedge layer pushed through the wall"),
        Case(
            "median dual",
            tangled(dual_of_sphere(0.25 / s), 10, 2, push=0.8),
            "median dual of a gmsh tet sphere",
        ),
    ]
    if mesquite_meshes is not None:
        for f in MESQUITE_FILES:
            path = mesquite_meshes / f
            if path.exists():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    cases.append(Case(f, hs.read(path), "Mesquite meshFiles"))
    return cases


def hepsmooth_row(case: Case) -> list[Any]:
    mesh = case.mesh
    free = free_nodes(mesh)
    with warnings.catch_warnings():  # compile this cell-type mix's passes before timing
        warnings.simplefilter("ignore")
        smooth_mesh(mesh, allow_invalid=True, max_iter=1, max_steps=1)
    t0 = time.perf_counter()
    try:
        out, info = smooth_mesh(mesh, return_info=True)
    except TangledMeshError as exc:
        return ["hepsmooth getme", "error", fmt(time.perf_counter() - t0), "—", "—", "—",
                str(exc)[:60]]  # fmt: skip
    total = time.perf_counter() - t0
    held_same = bool(np.array_equal(out.points[~free], mesh.points[~free]))
    left = invalid_by_reference(out)
    q, sj = min_quality(out)
    return ["hepsmooth getme", f"{left} / VTK {vtk_nonpositive(out)}",
            fmt(info.untangle.seconds, 3), fmt(total), fmt(q, 3), fmt(sj, 3),
            f"{info.untangle.rounds} rounds, held nodes identical: {held_same}"]  # fmt: skip


def basic_getme_row(case: Case, iterations: int = 200) -> list[Any]:
    """GETMe simultaneous without the invalid-cell reset (a candidate untangler)."""
    from hepsmooth.mesh.loops import MeshState

    A = mesh_arrays(case.mesh)
    state = MeshState(A, case.mesh.points, free_nodes(case.mesh))
    t0 = time.perf_counter()
    it = 0
    while it < iterations and not state.valid.all():
        state.getme_step(0.5, 1.0, 0.0, reset=False)
        it += 1
    left = int((~state.valid).sum())
    return ["basic GETMe (no reset)", f"{left}", fmt(time.perf_counter() - t0, 3), "—", "—",
            "—", f"{it} iterations"]  # fmt: skip


def gmsh_rows(case: Case, folder: Path) -> list[list[Any]]:
    """gmsh's ``UntangleMeshGeometry``, then that mesh after gmsh's own optimizers
    (GMSH_OPTIMIZERS), in a gmsh process of its own bounded by 3 PEER_TIMEOUT in all (its
    untangler alone took 52 s on the 1024-hex sphere)."""
    types = {b.type for b in case.mesh.blocks if is_volume(b.type)}
    if not types <= {"tetra", "hexahedron"}:
        return []  # gmsh's untangler takes tets and hexahedra only
    src, dst = folder / "in.msh", folder / "gmsh"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hs.write(src, case.mesh, file_format="gmsh22")
    for old in folder.glob("gmsh.*.msh"):
        old.unlink()
    cmd = [sys.executable, "-c", GMSH_WORKER, str(src), str(dst), *GMSH_OPTIMIZERS]
    note = ""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=3 * PEER_TIMEOUT,
                           check=False)  # fmt: skip
        stdout = p.stdout
        if p.returncode:
            note = f"gmsh exited with status {p.returncode}"
    except subprocess.TimeoutExpired as exc:
        stdout = exc.stdout.decode() if isinstance(exc.stdout, bytes) else exc.stdout or ""
        note = f"timed out after {3 * PEER_TIMEOUT} s"
    lines = [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]
    stages = [r for r in lines if "method" in r]
    topology = ", skin made by createTopology" if any("topology" in r for r in lines) else ""
    rows = []
    for i, name in enumerate(("gmsh UntangleMeshGeometry", "gmsh untangle + optimize")):
        done = stages[: 1 if i == 0 else len(stages)]
        if i and len(stages) < 2:
            break
        if not done:
            rows.append([name, "—", f"> {3 * PEER_TIMEOUT}", "—", "—", "—", note or "no result"])
            break
        out = hs.read(f"{dst}.{len(done) - 1}.msh")
        q, sj = min_quality(out)
        held = f"skin held: {skin_held(case.mesh, out)}{topology}"
        if i == 0:
            t = [fmt(done[0]["seconds"], 3), "—"]
            text = held + (f"; {note}" if note and len(stages) == 1 else "")
        else:
            t = [fmt(done[0]["seconds"], 3), fmt(sum(r["seconds"] for r in done))]
            ran = ", ".join(f"{r['method'] or 'default'} {r['seconds']:.2f} s" for r in done[1:])
            change = volume_cells(out) - volume_cells(case.mesh)
            text = f"optimize: {ran}; {change:+d} volume cells, {held}"
            text += f"; {note}" if note else ""
        rows.append([name, f"{invalid_by_reference(out)} / VTK {vtk_nonpositive(out)}", *t,
                     fmt(q, 3), fmt(sj, 3), text])  # fmt: skip
    return rows


def volume_cells(mesh: hs.Mesh) -> int:
    return sum(len(b.cells) for b in mesh.blocks if is_volume(b.type))


def skin_held(before: hs.Mesh, after: hs.Mesh) -> bool:
    """Whether ``after`` has as many nodes as ``before`` and a node where each skin
    (boundary) node of ``before`` was, to 1e-12 of the bounding box's diagonal (a file's
    round trip moves some by an ulp; gmsh may renumber the nodes it writes)."""
    from scipy.spatial import cKDTree

    if after.num_points != before.num_points:
        return False
    b = before.boundary_nodes()
    tol = 1e-12 * float(np.linalg.norm(np.ptp(before.points, axis=0)))
    if np.abs(after.points[b] - before.points[b]).max(initial=0.0) <= tol:
        return True
    return bool(cKDTree(after.points).query(before.points[b])[0].max(initial=0.0) <= tol)


def tmop_row(case: Case, python: Path, folder: Path) -> list[Any] | None:
    """MFEM's TMOP untangler (``benchmarks/tmop/driver.py``, run by ``python``, a virtual
    environment with PyMFEM): the mesh's skin held, metric 313, its iterations stopped after
    PEER_TIMEOUT seconds (the process killed after 2 PEER_TIMEOUT)."""
    types = {b.type for b in case.mesh.blocks if is_volume(b.type)}
    if not types <= {"tetra", "pyramid", "wedge", "hexahedron"}:
        return None  # no polyhedra in MFEM
    name = "MFEM TMOP (metric 313)"
    src, dst = folder / "tmop.vtk", folder / "tmop.npy"
    write_legacy_vtk(src, case.mesh)
    dst.unlink(missing_ok=True)
    cmd = [str(python), str(TMOP_DRIVER), "--time-limit", str(PEER_TIMEOUT), str(src), str(dst)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=2 * PEER_TIMEOUT,
                           check=False)  # fmt: skip
        r = json.loads(p.stdout.strip().splitlines()[-1])
    except subprocess.TimeoutExpired:
        return [name, "—", f"> {2 * PEER_TIMEOUT}", "—", "—", "—", "timed out (killed)"]
    except (json.JSONDecodeError, IndexError):
        err = (p.stderr.strip().splitlines() or ["no output"])[-1]
        return [name, "—", "—", "—", "—", "—", f"no result: {err[:80]}"]
    if r.get("error") or not dst.exists():
        return [name, "—", "—", "—", "—", "—", f"no result: {str(r.get('error'))[:80]}"]
    out = case.mesh.with_points(np.load(dst))
    held = skin_held(case.mesh, out)
    q, sj = min_quality(out)
    note = (f"{r['iterations']} Newton iterations, min det T {r['min_detT_before']:.2g} -> "
            f"{r['min_detT_after']:.2g}, skin held: {held}")  # fmt: skip
    if r.get("fd_retries"):
        note += f", {r['fd_retries']} restarts with a smaller difference step"
    if r.get("stopped_by_time_limit"):
        note += f", stopped at the {PEER_TIMEOUT} s limit"
    elif not r.get("converged"):
        note += ", not converged"
    return [name, f"{invalid_by_reference(out)} / VTK {vtk_nonpositive(out)}",
            fmt(r["seconds"], 3), fmt(r["seconds"] + r["setup_seconds"]), fmt(q, 3),
            fmt(sj, 3), note]  # fmt: skip


def write_legacy_vtk(path: Path, mesh: hs.Mesh) -> None:
    """The volume cells of ``mesh`` as a legacy VTK 3.0 ASCII file (``CELLS``/``CELL_TYPES``),
    the layout Mesquite's ``MeshImpl::read_vtk`` reads (VTK 9 writes 5.1's offsets and
    connectivity arrays, which it does not)."""
    blocks = [b for b in mesh.blocks if b.type in hs.elements.cells.CELL_TYPES]
    n = sum(len(b) for b in blocks)
    size = sum(len(b) * (b.cells.shape[1] + 1) for b in blocks)
    lines = ["# vtk DataFile Version 3.0", "hepsmooth benchmark mesh", "ASCII",
             "DATASET UNSTRUCTURED_GRID", f"POINTS {mesh.num_points} double"]  # fmt: skip
    lines += [" ".join(repr(float(x)) for x in p) for p in mesh.points]
    lines.append(f"CELLS {n} {size}")
    for b in blocks:
        lines += [f"{len(c)} " + " ".join(map(str, c)) for c in b.cells]
    lines.append(f"CELL_TYPES {n}")
    for b in blocks:
        lines += [str(vtk_id_of(b.type))] * len(b)
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def mesquite_rows(case: Case, driver: Path, folder: Path) -> list[list[Any]]:
    """Mesquite's UntangleWrapper with each objective (``benchmarks/mesquite/driver.cpp``;
    its skin held, as hepsmooth's boundary): CPU time, our count of what it left invalid,
    and its own inverse mean ratio over the valid cells after."""
    types = {b.type for b in case.mesh.blocks if is_volume(b.type)}
    if not types <= {"tetra", "pyramid", "wedge", "hexahedron"}:
        return []  # Mesquite's VTK reader takes no polyhedra
    src = folder / "in.vtk"
    write_legacy_vtk(src, case.mesh)
    rows = []
    for mode in MESQUITE_MODES:
        dst = folder / f"{mode}.vtk"
        dst.unlink(missing_ok=True)
        try:
            p = subprocess.run([str(driver), mode, str(src), str(dst)], capture_output=True,
                               text=True, timeout=PEER_TIMEOUT, check=False)  # fmt: skip
            r = json.loads(p.stdout.strip().splitlines()[-1])
        except subprocess.TimeoutExpired:
            rows.append([f"Mesquite {mode}", "—", f"> {PEER_TIMEOUT}", "—", "—", "—", "timed out"])
            continue
        except (json.JSONDecodeError, IndexError):
            rows.append([f"Mesquite {mode}", "—", "—", "—", "—", "—", "no result"])
            continue
        out = hs.read(dst) if dst.exists() else None
        left = invalid_by_reference(out) if out is not None else "—"
        q, sj = min_quality(out) if out is not None else (None, None)
        note = f"its IMR avg/max {fmt(r.get('imr_after_valid_avg'), 3)}/" + fmt(
            r.get("imr_after_valid_max"), 2
        )
        rows.append([f"Mesquite {mode}", f"{left}", fmt(r.get("cpu_seconds"), 3), "—",
                     fmt(q, 3), fmt(sj, 3),
                     note + (", Mesquite error" if r.get("error") else "")])  # fmt: skip
    return rows


def morph_lines(quick: bool) -> tuple[list[str], list[Goal]]:
    """The largest shift (in units of the body's cell size) that ends with 0 invalid cells."""
    h = 0.4 if quick else 0.25
    mesh = gm.sphere_in_box(h=h)
    b = mesh.boundary_nodes()
    body = np.zeros(mesh.num_points, dtype=bool)
    body[b[np.linalg.norm(mesh.points[b], axis=1) < 0.5]] = True
    size = h / 2  # the ball's surface is meshed at h / 2
    fixed = ~free_nodes(mesh)
    A = mesh_arrays(mesh)
    # the ball's gap to the box is 0.65: a shift past it cannot end valid
    fractions = (0.1, 0.2, 0.4, 1.0, 2.0, 3.0, 4.0, 5.0) if not quick else (0.4, 2.0)
    rows, largest = [], {"plain": 0.0, 1: 0.0, 10: 0.0}
    for f in fractions:
        a = np.radians(15.0)
        R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1.0]])
        d = np.zeros_like(mesh.points)
        d[body] = mesh.points[body] @ R.T - mesh.points[body] + [f * size, 0.0, 0.0]
        from hepsmooth.mesh.morph import harmonic_extension

        plain = mesh.with_points(mesh.points + harmonic_extension(A.neighbours, fixed | body, d))
        row = [f"{f:g}", invalid_by_reference(plain)]
        if row[1] == 0:
            largest["plain"] = f
        for steps in (1, 10):
            t0 = time.perf_counter()
            try:
                out, info = smooth_mesh(mesh, displace=d, steps=steps, return_info=True)
                left = invalid_by_reference(out)
                row += [left, fmt(info.after["all"].min, 3), fmt(time.perf_counter() - t0)]
                if left == 0:
                    largest[steps] = f
            except TangledMeshError:
                row += ["error", "—", fmt(time.perf_counter() - t0)]
        rows.append(row)
    lines = [
        f"A ball (radius 0.35) in the box [-1, 1]³, gmsh tets ({mesh.num_cells} cells), the "
        f"ball's surface moved by a fraction of its cell size ({size:g}) along x and turned "
        '15° about z; the box held. "plain": the harmonic extension alone, no untangling '
        "or smoothing; then `smooth_mesh(mesh, displace=d, steps=K)` (combined GETMe).",
        "",
        *table(
            [
                "shift / cell size",
                "plain: invalid",
                "K=1: invalid",
                "K=1: min q",
                "K=1: s",
                "K=10: invalid",
                "K=10: min q",
                "K=10: s",
            ],
            rows,
            "rrrrrrrr",
        ),
        "",
        f"Largest shift ending with 0 invalid cells: plain {largest['plain']:g}, "
        f"K = 1: {largest[1]:g}, K = 10: {largest[10]:g} cell sizes (of those tried).",
    ]
    goal = Goal("morphing: largest valid shift, K = 10, / plain extension's", largest[10] /
                max(largest["plain"], 1e-9), ">=", 1.0)  # fmt: skip
    return lines, [goal]


def untangling_section(cfg: Any = None, mesquite: Path | None = None,
                       mesquite_meshes: Path | None = None,
                       tmop: Path | None = None) -> Section:  # fmt: skip
    """The suite, hepsmooth's default and the peers, and morphing."""
    sec = Section("Untangling")
    if not peers.have("gmsh"):
        sec.lines.append("Not measured: needs gmsh (`pip install -e '.[test]'`).")
        return sec
    quick = bool(getattr(cfg, "quick", False))
    mesquite = mesquite or _env_path("MESQUITE_DRIVER")
    mesquite_meshes = mesquite_meshes or _env_path("MESQUITE_MESHES")
    tmop = tmop or _env_path("TMOP_PYTHON")
    have_tmop = tmop is not None and tmop.exists()
    cases = suite(quick, mesquite_meshes)
    header = ["mesh", "cells", "invalid before", "untangler", "invalid after (reference / VTK)",
              "untangle s", "total s", "min q after", "min SJ after (VTK)", "note"]  # fmt: skip
    rows, untangled = [], 0
    ratios = {"mesquite": [], "gmsh": [], "gmsh_only": 0, "q_gmsh": [], "sj_gmsh": [],
              "tmop_runs": 0, "tmop_only": 0}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            before = invalid_by_reference(case.mesh)
            mine = hepsmooth_row(case)
            ok = mine[1].startswith("0 /")
            untangled += ok
            results = [mine, basic_getme_row(case)]
            results += gmsh_rows(case, Path(tmp))
            if have_tmop:
                t = tmop_row(case, tmop, Path(tmp))
                results += [t] if t else []
            if not quick and mesquite is not None and mesquite.exists():
                results += mesquite_rows(case, mesquite, Path(tmp))
            _peer_ratios(ratios, mine, ok, results[2:])
            for i, r in enumerate(results):
                first = [case.name, case.types, before] if i == 0 else ["", "", ""]
                rows.append(first + r)
    tmop_text = (
        f"MFEM's TMOP (PyMFEM, `benchmarks/tmop/`, run by `{tmop}`): metric 313, ideal-shape "
        "unit-size targets, Newton with MINRES and finite-difference derivatives, the skin "
        f"held, its iterations stopped after {PEER_TIMEOUT} s; its untangling time is the "
        "Newton solve, the total with MFEM's setup"
        if have_tmop
        else "MFEM's TMOP: skipped here, no PyMFEM interpreter given (`--tmop PYTHON` or "
        "`TMOP_PYTHON`, `benchmarks/tmop/README.md`)"
    )
    sec.lines += [
        "Tangled meshes (the suite in the module docstring); every output counted by the "
        "NumPy corner/decomposition reference and VTK's scaled Jacobian (<= 0), and its "
        "smallest cell quality by two measures: hepsmooth's normalized quality (`min q`, "
        "`hs.cell_quality`) and VTK's scaled Jacobian (`min SJ`, fixed-node types). "
        "hepsmooth: `smooth_mesh(mesh)` with every default (untangling, then combined GETMe; "
        "boundary and region interfaces held); its untangling time is the phase alone, the "
        "total the whole call. Peers run on the same file, the skin held. gmsh (its own "
        "process; on a file of volume cells alone, Mesquite's, `createTopology` first, or "
        "gmsh moves the skin too): `UntangleMeshGeometry` (tets and hexahedra only), then "
        "that mesh after gmsh's "
        'optimizers: `optimize("")`, the default tet optimizer, which only acts on tets '
        'below `Mesh.OptimizeThreshold` (0.3), and `optimize("Relocate3D")`, its node '
        'relocation, the one that takes hexahedra ("Netgen" does nothing on a mesh read '
        "from a file, and with `force=True` crashes gmsh); the untangle + optimize row's "
        "untangling time is the untangler's, its total both. "
        f"{tmop_text}. Mesquite only where its driver is built (`benchmarks/mesquite/`)"
        + (", and not in a quick run." if quick else "."),
        "",
        *table(header, rows, "llrllrrrrl"),
        "",
    ]
    sec.goals.append(Goal("untangling: meshes of the suite left with 0 invalid cells (%)",
                          100.0 * untangled / len(cases), ">=", 100.0))  # fmt: skip
    if ratios["mesquite"]:
        sec.goals.append(Goal("untangling time / Mesquite's fastest objective that untangles "
                              "the mesh (largest over meshes)", max(ratios["mesquite"]), "<=",
                              1.0))  # fmt: skip
    if ratios["gmsh"]:
        sec.goals.append(Goal("untangling time / gmsh UntangleMeshGeometry's (largest over its "
                              "tet and hex meshes)", max(ratios["gmsh"]), "<=", 0.1))  # fmt: skip
        sec.goals.append(Goal("meshes gmsh untangles and hepsmooth does not",
                              ratios["gmsh_only"], "<=", 0))  # fmt: skip
    if ratios["q_gmsh"]:
        sec.goals.append(Goal("after smoothing a minimum quality at least as high as gmsh "
                              "untangle + gmsh optimize: min q / gmsh's (smallest over the "
                              "meshes both untangle)", min(ratios["q_gmsh"]), ">=",
                              1.0))  # fmt: skip
        sec.goals.append(Goal("after smoothing a minimum quality at least as high as gmsh "
                              "untangle + gmsh optimize: VTK min scaled Jacobian / gmsh's "
                              "(smallest over the meshes both untangle)",
                              min(ratios["sj_gmsh"]), ">=", 1.0))  # fmt: skip
    if ratios["tmop_runs"]:
        sec.goals.append(Goal("meshes MFEM TMOP untangles and hepsmooth does not",
                              ratios["tmop_only"], "<=", 0))  # fmt: skip
    lines, goals = morph_lines(quick)
    sec.lines += ["### Morphing", "", *lines]
    sec.goals += goals
    return sec


def _peer_ratios(ratios: dict, mine: list, ok: bool, peers_rows: list[list[Any]]) -> None:
    """hepsmooth's untangling time over each peer's: Mesquite's fastest objective that left
    0 invalid cells (CPU seconds), gmsh's untangler (wall seconds); hepsmooth's minimum
    qualities over gmsh untangle + optimize's where both leave 0 invalid cells."""
    t = float(mine[2]) if mine[2] not in ("—", "error") else float("nan")
    fastest = [float(r[2]) for r in peers_rows
               if r[0].startswith("Mesquite") and r[1] == "0" and r[2][0].isdigit()]  # fmt: skip
    if fastest:
        ratios["mesquite"].append(t / min(fastest))
    gmsh = [r for r in peers_rows if r[0].startswith("gmsh")]
    for r in gmsh:
        if r[0] == "gmsh UntangleMeshGeometry" and r[2][0].isdigit():
            ratios["gmsh"].append(t / float(r[2]))
        if r[0] == "gmsh untangle + optimize" and ok and r[1].startswith("0 /"):
            ratios["q_gmsh"].append(float(mine[4]) / float(r[4]))
            ratios["sj_gmsh"].append(float(mine[5]) / float(r[5]))
    ratios["gmsh_only"] += not ok and any(r[1].startswith("0 /") for r in gmsh)
    tmop = [r for r in peers_rows if r[0].startswith("MFEM TMOP")]
    if tmop:
        ratios["tmop_runs"] += 1
        ratios["tmop_only"] += not ok and tmop[0][1].startswith("0 /")


def _env_path(name: str) -> Path | None:
    value = os.environ.get(name)
    return Path(value) if value else None


def main(argv=None) -> int:
    import argparse

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--mesquite", type=Path, help="Mesquite driver (benchmarks/mesquite)")
    p.add_argument("--mesquite-meshes", type=Path, help="folder of Mesquite's tangled meshes")
    p.add_argument("--tmop", type=Path, help="Python with PyMFEM (benchmarks/tmop)")
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args(argv)
    return section_main(lambda cfg: untangling_section(cfg, args.mesquite,
                                                      args.mesquite_meshes, args.tmop),
                        __doc__, ["--threads", str(args.threads)] + (["--quick"] if args.quick
                                                                     else []))  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())

"""Mesquite side by side (issue 29 item 4): its smoothing wrappers against hepsmooth's methods.

The same meshes go through both tools in one run, the boundary (skin) held:

* Mesquite's public smoothing meshes (``meshFiles/3D/vtk``, MESQUITE_FILES: the untangled
  tet and hex volume files with free nodes, and the one mixed hex/pyramid/tet file, which is
  tangled) when a folder holding them is given (``--mesquite-meshes DIR`` or
  ``MESQUITE_MESHES``; searched recursively);
* gmsh meshes (``hepsmooth.testing.gmsh_meshes``): tets of an OCC sphere at 10⁴, 10⁵ and
  10⁶ cells and hexahedra of an OCC sphere at 10⁴ and 10⁵, their interior nodes moved by up
  to ``external_meshes.DISTORT`` × their shortest edge (``distort_interior``, every cell
  still valid).

Mesquite (``benchmarks/mesquite/``, ``--mesquite DRIVER`` or ``MESQUITE_DRIVER``):
``ShapeImprovementWrapper`` and ``LaplaceWrapper``, after ``UntangleWrapper`` (beta) on a
tangled mesh; its optimisation time (CPU seconds in the wrapper calls, as its driver
reports) and its process wall (reading and writing the same legacy VTK file). hepsmooth:
``getme``, ``getme-simultaneous`` and ``laplace``; the warm in-process ``smooth_mesh`` time
(its passes compiled by a one-iteration call first) and the ``hepsmooth smooth IN.vtk
OUT.vtk`` wall with a warm numba cache (the same file Mesquite reads; the first run of each
cell-type mix and method is not timed).

Every output is measured one way: the inverse mean ratio (Mesquite's
``IdealWeightInverseMeanRatio`` definition, computed by :func:`inverse_mean_ratio`, one NumPy
function, on both tools' outputs) min/avg/max over the free cells (a cell with a free node,
as Mesquite's QualityAssessor counts them), VTK's scaled Jacobian minimum over all cells,
and the invalid cells by the NumPy corner/decomposition reference and by VTK::

    python benchmarks/mesquite_smoothing.py [--quick] [--mesquite DRIVER]
        [--mesquite-meshes DIR] [--sizes 1e4 1e5 1e6] [--output FILE]

Also a section of ``compare.py`` (``--sections mesquite``).
"""

from __future__ import annotations

import argparse
import json
import math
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
import workloads
from external_meshes import DISTORT, SEED
from sections import Goal, Section, emit, fmt, table
from untangling import (
    free_nodes,
    invalid_by_reference,
    min_quality,
    vtk_nonpositive,
    write_legacy_vtk,
)

import hepsmooth as hs
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.testing import gmsh_meshes as gm

#: Mesquite's untangled volume meshes with free nodes, and its one mixed mesh (tangled).
#: Left out: the quadratic and 2D files, those with at most 3 free nodes (cube_hex_*,
#: hex_2_with_bound, hexes_4by2by2, single_hex, cube_tet_2, tet_1, tet_2_with_bound,
#: two_tets_shape, the wedge and pyramid toys), sph-10-zsquare (quads), cub_fru_scaled_100
#: (cub_fru × 100) and cube-clip-12 (not in the mirror); the tangled hex/tet files are the
#: untangling section's.
MESQUITE_FILES = ("tire.vtk", "cube-clip-5.vtk", "flat-tet-sphere.vtk", "cub_wedge_like.vtk",
                  "1000hex-block-internal-bias.vtk", "large_box_hex_1000.vtk",
                  "small_box_hex_1000.vtk", "cub_fru.vtk", "mixed-hex-pyr-tet.vtk")  # fmt: skip
#: gmsh meshes: ``(family, generator, {cells: h})`` (h found for about that many cells).
GMSH_CASES = (
    ("tet sphere", gm.tet_sphere, {10**4: 0.126, 10**5: 0.058, 10**6: 0.027}),
    ("hex sphere", gm.hex_sphere, {10**4: 0.2, 10**5: 0.093}),
)
QUICK_GMSH = {"tet sphere": 0.35}  # the hex sphere's sequential phase takes seconds
METHODS = ("getme", "getme-simultaneous", "laplace")
#: The options of a one-iteration call that compiles a method's passes before timing.
WARM = {"getme": {"max_iter": 1, "max_steps": 1}, "getme-simultaneous": {"max_iter": 1},
        "laplace": {"max_iter": 1}}  # fmt: skip
#: Seconds Mesquite's wrappers may take (its own CPU-time criterion), and its process.
MESQUITE_CPU_LIMIT = 300
MESQUITE_TIMEOUT = 900
#: ``hepsmooth smooth`` may take this long.
CLI_TIMEOUT = 900

# -- the inverse mean ratio ------------------------------------------------------------------

_S3, _S6 = 1.0 / math.sqrt(3.0), 1.0 / math.sqrt(6.0)
#: Corners of each type as ``(x0, x1, x2, x3)`` local nodes (Mesquite's tables, in
#: hepsmooth's node order, which is the order of those tables: a wedge's ``(0,1,2)``
#: counter-clockwise seen from ``(3,4,5)``; Mesquite's VTK reader mirrors wedges,
#: ``(0,2,1,3,5,4)``, so this suite has none) and the map ``W⁻¹`` of that corner's ideal
#: element: column j of ``T = A W⁻¹`` is ``Σ_i x_i W⁻¹[i, j]``.
_CORNERS = {
    "tetra": ((0, 1, 2, 3),),
    "pyramid": tuple((i, (i + 1) % 4, (i + 3) % 4, 4) for i in range(4)),
    "wedge": ((0, 1, 2, 3), (1, 2, 0, 4), (2, 0, 1, 5), (3, 5, 4, 0), (4, 3, 5, 1),
              (5, 4, 3, 2)),
    "hexahedron": ((0, 1, 3, 4), (1, 2, 0, 5), (2, 3, 1, 6), (3, 0, 2, 7), (4, 7, 5, 0),
                   (5, 4, 6, 1), (6, 5, 7, 2), (7, 6, 4, 3)),
}  # fmt: skip
_W_INV = {
    "tetra": np.array([[-1, -_S3, -_S6], [1, -_S3, -_S6], [0, 2 * _S3, -_S6], [0, 0, 3 * _S6]]),
    "pyramid": np.array([[-1, -1, 0], [1, 0, -0.5], [0, 1, -0.5], [0, 0, 1]]),
    "wedge": np.array([[-1, -_S3, -1], [1, -_S3, 0], [0, 2 * _S3, 0], [0, 0, 1]]),
    "hexahedron": np.array([[-1, -1, -1], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float),
}


def inverse_mean_ratio(points: np.ndarray, cells: np.ndarray, cell_type: str):
    """Mesquite's ``IdealWeightInverseMeanRatio`` of each cell: ``|T|²_F / (3 det(T)^(2/3))``
    of ``T = A W⁻¹`` at each corner of the cell (``W``: that corner of the ideal element),
    averaged over the corners; 1 for the ideal cell. Returns ``(values, valid)``; a cell
    with a corner ``det T <= 0`` is invalid (value NaN), as Mesquite reports it."""
    corners = np.asarray(_CORNERS[cell_type])
    X = points[cells[:, corners]]  # (M, corners, 4, 3)
    T = np.einsum("mcia,ij->mcaj", X, _W_INV[cell_type])
    det = np.linalg.det(T)
    ok = det > 0
    f = np.einsum("mcaj,mcaj->mc", T, T)
    value = f / (3.0 * np.cbrt(np.where(ok, det, 1.0)) ** 2)
    valid = ok.all(axis=1)
    return np.where(valid, value.mean(axis=1), np.nan), valid


def imr_stats(mesh: hs.Mesh, free: np.ndarray) -> dict[str, float]:
    """Inverse mean ratio min/avg/max over the valid free cells (those with a free node),
    and how many free cells are invalid (``free_invalid``) and counted (``cells``)."""
    values, invalid = [], 0
    for block in mesh.blocks:
        if block.type not in _CORNERS:
            continue
        v, ok = inverse_mean_ratio(mesh.points, block.cells, block.type)
        moving = free[block.cells].any(axis=1)
        values.append(v[moving & ok])
        invalid += int((moving & ~ok).sum())
    v = np.concatenate(values) if values else np.empty(0)
    nan = float("nan")
    return {"min": float(v.min()) if len(v) else nan, "avg": float(v.mean()) if len(v) else nan,
            "max": float(v.max()) if len(v) else nan, "free_invalid": invalid,
            "cells": len(v) + invalid}  # fmt: skip


# -- the cases -------------------------------------------------------------------------------


@dataclass
class Case:
    """One mesh of the suite, its file (the legacy VTK that both tools read) and results."""

    name: str
    group: str  # "Mesquite", or the gmsh mesh family ("tet sphere", "hex sphere")
    mesh: hs.Mesh
    source: str
    path: Path | None = None
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def family(self) -> str:
        """The cell-type mix (the CLI's untimed first run is one per family and method)."""
        return "+".join(sorted({b.type for b in self.mesh.blocks if b.type in _CORNERS}))

    @property
    def cells(self) -> int:
        return sum(len(b) for b in self.mesh.blocks if b.type in _CORNERS)

    @property
    def types(self) -> str:
        counts: dict[str, int] = {}
        for b in self.mesh.blocks:
            if b.type in _CORNERS:
                counts[b.type] = counts.get(b.type, 0) + len(b)
        return ", ".join(f"{n} {t}" for t, n in counts.items())


def mesquite_files(folder: Path | None, quick: bool) -> list[Path]:
    if folder is None or not folder.exists():
        return []
    names = MESQUITE_FILES[4:5] if quick else MESQUITE_FILES
    found = [next(iter(sorted(folder.rglob(n))), None) for n in names]
    return [p for p in found if p is not None]


def gmsh_cases(sizes: tuple[int, ...], quick: bool):
    """``(name, group, mesh, source)`` of the distorted gmsh meshes, smallest first."""
    for family, make, by_size in GMSH_CASES:
        if quick:
            steps = [QUICK_GMSH[family]] if family in QUICK_GMSH else []
        else:
            steps = [by_size[n] for n in sizes if n in by_size]
        for h in steps:
            mesh = make(h=h)
            mesh = distort_interior(mesh, DISTORT, seed=SEED, edge=gm.shortest_edges(mesh))
            yield f"{family}, h = {h:g}", family, mesh, f"gmsh `{make.__name__}(h={h:g})`"


# -- the runs --------------------------------------------------------------------------------


def measure(case: Case, out: hs.Mesh, free: np.ndarray) -> dict[str, Any]:
    """The quality columns of one output (both tools the same way)."""
    _, sj = min_quality(out)
    return {"imr": imr_stats(out, free), "sj": sj,
            "invalid": f"{invalid_by_reference(out)} / VTK {vtk_nonpositive(out)}"}  # fmt: skip


def held_moved(before: hs.Mesh, after: hs.Mesh, free: np.ndarray) -> float:
    """The largest move of a held node over the bounding box's diagonal (Mesquite writes 10
    significant digits, so its held nodes come back within ~1e-10)."""
    diag = float(np.linalg.norm(np.ptp(before.points, axis=0)))
    return float(np.abs(after.points[~free] - before.points[~free]).max(initial=0.0)) / diag


def _smooth(mesh: hs.Mesh, method: str, repeat: int):
    """``(best seconds, output, info)`` of warm in-process ``smooth_mesh`` calls."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hs.smooth_mesh(mesh, method, allow_invalid=True, **WARM[method])
        seconds, out, info = math.inf, None, None
        for _ in range(repeat):
            t0 = time.perf_counter()
            out, info = hs.smooth_mesh(mesh, method, return_info=True)
            seconds = min(seconds, time.perf_counter() - t0)
    return seconds, out, info


def cli_wall(case: Case, method: str, dst: Path, repeat: int, warmed: set | None):
    """``(best wall, smooth_mesh seconds it reported)`` of ``hepsmooth smooth`` on the case's
    file with this process's numba thread count; the first run of each family and method is
    not timed, unless ``warmed`` is None."""
    import numba

    exe = str(Path(sys.executable).with_name("hepsmooth"))
    cmd = [exe, "smooth", str(case.path), str(dst), "--method", method, "--quiet", "--json"]
    env = {**os.environ, "NUMBA_NUM_THREADS": str(numba.get_num_threads())}
    if warmed is not None and (case.family, method) not in warmed:
        subprocess.run(cmd, check=True, capture_output=True, timeout=CLI_TIMEOUT, env=env)
        warmed.add((case.family, method))
    best = (math.inf, None)
    for _ in range(repeat):
        t0 = time.perf_counter()
        p = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=CLI_TIMEOUT,
                           env=env)  # fmt: skip
        wall = time.perf_counter() - t0
        if wall < best[0]:
            best = (wall, json.loads(p.stdout).get("seconds"))
    return best


def hepsmooth_rows(case: Case, folder: Path, cli_methods: tuple[str, ...], repeat: int,
                   warmed: set | None, two_threads: bool = False) -> None:  # fmt: skip
    """The input's row, then each method in process (warm, best of ``repeat``) and, for
    ``cli_methods``, ``hepsmooth smooth`` end to end (:func:`cli_wall`); ``two_threads``:
    getme in process with 2 numba threads too."""
    mesh, free = case.mesh, free_nodes(case.mesh)
    case.rows.append({"tool": "input", **measure(case, mesh, free),
                      "note": f"{int(free.sum())} free nodes"})  # fmt: skip
    for method in METHODS:
        seconds, out, info = _smooth(mesh, method, repeat)
        note = f"{info.iterations} iterations"
        note += f", {info.sequential_steps} sequential steps" if info.sequential_steps else ""
        note += f", untangled in {info.untangle.rounds} rounds" if info.untangle.ran else ""
        row = {"tool": f"hepsmooth {method}", "seconds": seconds, "wall": None,
               **measure(case, out, free), "held": held_moved(mesh, out, free),
               "iterations": info.iterations}  # fmt: skip
        if method in cli_methods:
            dst = folder / f"hs-{method}.vtk"
            row["wall"], row["inner"] = cli_wall(case, method, dst, repeat, warmed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                diff = float(np.abs(hs.read(dst).points - out.points).max())
            note += f"; CLI: smooth_mesh {fmt(row['inner'], 2)} s of it, output vs in-process "
            note += f"{diff:.0e}"
        case.rows.append({**row, "note": note})
        if two_threads and method == "getme":
            with workloads.numba_threads(2):
                t2, out2, _ = _smooth(mesh, method, repeat)
            case.rows.append({"tool": "hepsmooth getme, 2 threads", "seconds": t2, "wall": None,
                              **measure(case, out2, free), "held": held_moved(mesh, out2, free),
                              "note": "in process only"})  # fmt: skip


def mesquite_modes(case: Case) -> tuple[str, ...]:
    tangled = invalid_by_reference(case.mesh) > 0
    return ("untangle-beta+shape", "untangle-beta+laplace") if tangled else ("shape", "laplace")


def mesquite_rows(case: Case, driver: Path, folder: Path) -> None:
    """Mesquite's wrappers on the case's file (``benchmarks/mesquite/driver.cpp``, the skin
    fixed): its optimisation CPU time, the process wall, our measures of its output."""
    free = free_nodes(case.mesh)
    for mode in mesquite_modes(case):
        dst = folder / f"mq-{mode}.vtk"
        dst.unlink(missing_ok=True)
        cmd = [str(driver), f"--cpu-limit={MESQUITE_CPU_LIMIT}", mode, str(case.path), str(dst)]
        row: dict[str, Any] = {"tool": f"Mesquite {mode}", "seconds": None, "wall": None}
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=MESQUITE_TIMEOUT,
                               check=False)  # fmt: skip
            row["wall"] = time.perf_counter() - t0
            r = json.loads(p.stdout.strip().splitlines()[-1])
        except subprocess.TimeoutExpired:
            case.rows.append({**row, "note": f"timed out after {MESQUITE_TIMEOUT} s"})
            continue
        except (json.JSONDecodeError, IndexError):
            case.rows.append({**row, "note": "no result"})
            continue
        row["seconds"] = r.get("cpu_seconds")
        if not dst.exists():
            case.rows.append({**row, "note": "no output" + (", error" if r.get("error") else "")})
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = hs.read(dst)
        after = r.get("after", {})
        own = (after.get("imr_free_avg"), after.get("imr_free_max"))
        note = (f"its own report: avg/max {fmt(own[0], 3)}/{fmt(own[1], 3)}; optimisation wall "
                f"{fmt(r.get('wall_seconds'), 2)} s; {r.get('fixed')} fixed")  # fmt: skip
        if r.get("timed_out") or (r.get("cpu_seconds") or 0) >= MESQUITE_CPU_LIMIT:
            note += f"; stopped at its {MESQUITE_CPU_LIMIT} s CPU limit"
        if r.get("error"):
            note += f"; Mesquite error in {r.get('error_stage')}"
        if r.get("fixed") != int((~free).sum()):
            note += f"; hepsmooth holds {int((~free).sum())}"
        row.update(
            measure(case, out, free), held=held_moved(case.mesh, out, free), own=own, note=note
        )
        case.rows.append(row)


def run_suite(quick: bool, sizes: tuple[int, ...], driver: Path | None,
              meshes: Path | None) -> list[Case]:  # fmt: skip
    """Every case through hepsmooth and (with a driver) Mesquite, one case at a time."""
    import numba

    cases, warmed = [], set()
    threads, can_two = numba.get_num_threads(), numba.config.NUMBA_NUM_THREADS >= 2
    sources = [(p.name, "Mesquite", _read(p), "Mesquite `meshFiles`")
               for p in mesquite_files(meshes, quick)]  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for item in [*sources, *gmsh_cases(sizes, quick)]:
            case = Case(*item)
            case.path = folder / "in.vtk"
            write_legacy_vtk(case.path, case.mesh)
            case.mesh = _read(case.path)  # as both tools read it: float64 (some files are float32)
            cli = METHODS[:1] if quick or case.cells > 500_000 else METHODS
            repeat = 1 if quick or case.cells > 50_000 else 3
            print(f"[mesquite] {case.name}: {case.cells} cells", file=sys.stderr, flush=True)
            two = not quick and threads == 1 and can_two and case.cells <= 20_000
            hepsmooth_rows(case, folder, cli, repeat, None if quick else warmed, two)
            if driver is not None:
                mesquite_rows(case, driver, folder)
            cases.append(case)
    return cases


def _read(path: Path) -> hs.Mesh:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return hs.read(path)


# -- the section -----------------------------------------------------------------------------

HEADER = ("mesh", "cells", "tool / method", "optimisation / smooth_mesh s", "process wall s",
          "IMR min", "IMR avg", "IMR max", "min SJ (VTK)", "invalid (reference / VTK)",
          "held nodes moved / diagonal", "note")  # fmt: skip


def table_rows(cases: list[Case]) -> list[list[Any]]:
    rows = []
    for case in cases:
        for i, r in enumerate(case.rows):
            imr = r.get("imr", {})
            first = [case.name, case.types] if i == 0 else ["", ""]
            rows.append([*first, r["tool"], fmt(r.get("seconds"), 3), fmt(r.get("wall"), 2),
                         fmt(imr.get("min"), 3), fmt(imr.get("avg"), 3), fmt(imr.get("max"), 3),
                         fmt(r.get("sj"), 3), r.get("invalid", "—"),
                         "—" if r.get("held") is None else f"{r['held']:.0e}",
                         r.get("note", "")])  # fmt: skip
    return rows


def _row(case: Case, tool: str) -> dict[str, Any] | None:
    return next((r for r in case.rows if r["tool"] == tool), None)


def per_iteration(cases: list[Case]) -> dict[int, float]:
    """``{cells: seconds per cell per getme-simultaneous iteration}`` on the tet spheres."""
    out = {}
    for case in cases:
        r = _row(case, "hepsmooth getme-simultaneous")
        if case.group == "tet sphere" and r and r["iterations"]:
            out[case.cells] = r["seconds"] / (r["iterations"] * case.cells)
    return out


def goals(cases: list[Case]) -> list[Goal]:
    """The issue's goals on the 10⁴-cell tet meshes (Mesquite's tire, gmsh's sphere) and the
    largest tet sphere; Mesquite's only where it ran."""
    out = []
    small = [c for c in cases if c.name == "tire.vtk" or
             (c.group == "tet sphere" and 5_000 <= c.cells <= 20_000)]  # fmt: skip
    for c in small:
        mine, mq = _row(c, "hepsmooth getme"), _row(c, "Mesquite shape")
        label = f"{c.name} ({c.cells} tets)"
        if mine and mine["wall"] is not None:
            why = (f"smooth_mesh: {mine['seconds']:.3f} s warm in process, "
                   f"{fmt(mine.get('inner'), 2)} s inside the CLI")  # fmt: skip
            out.append(Goal(f"{label}: `hepsmooth smooth` wall, warm cache [s]", mine["wall"],
                            "<=", 1.0, why))  # fmt: skip
        if mine and mq and mq.get("seconds") and mine["wall"] is not None:
            out.append(Goal(f"{label}: `hepsmooth smooth` wall / Mesquite shape optimisation",
                            mine["wall"] / mq["seconds"], "<=", 2.0,
                            _in_process(mine, mq)))  # fmt: skip
            out.append(Goal(f"{label}: getme minimum quality (1 / IMR max) / Mesquite shape's",
                            mq["imr"]["max"] / mine["imr"]["max"], ">=", 1.0))  # fmt: skip
    spheres = [c for c in cases if c.group == "tet sphere"]
    if spheres and spheres[-1].cells >= 500_000:
        big = spheres[-1]
        mine, mq = _row(big, "hepsmooth getme"), _row(big, "Mesquite shape")
        if mine and mq and mq.get("seconds") and mine["wall"] is not None:
            out.append(Goal(f"{big.name} ({big.cells} tets): `hepsmooth smooth` wall / Mesquite "
                            "shape optimisation", mine["wall"] / mq["seconds"], "<=", 1.0,
                            _in_process(mine, mq)))  # fmt: skip
    per = per_iteration(cases)
    if len(per) >= 2:
        n0 = min(per)
        out.append(Goal("getme-simultaneous time per cell per iteration, largest over the "
                        f"bigger tet spheres / {n0} tets'",
                        max(per[n] for n in per if n != n0) / per[n0], "<=", 1.5))  # fmt: skip
    return out


def _in_process(mine: dict[str, Any], mq: dict[str, Any]) -> str:
    return (f"in process (warm smooth_mesh): {mine['seconds'] / mq['seconds']:.2f}×; "
            f"Mesquite's process wall {mq['wall']:.2f} s")  # fmt: skip


def imr_agreement(cases: list[Case]) -> float | None:
    """Largest relative difference between our IMR avg/max of Mesquite's outputs and its own
    free-cell report (where its output has no invalid free cell)."""
    diffs = []
    for case in cases:
        for r in case.rows:
            own = r.get("own")
            if own and None not in own and r["imr"]["free_invalid"] == 0:
                diffs += [abs(r["imr"]["avg"] / own[0] - 1), abs(r["imr"]["max"] / own[1] - 1)]
    return max(diffs) if diffs else None


def mesquite_section(cfg: Any = None, driver: Path | None = None, meshes: Path | None = None,
                     sizes: tuple[int, ...] | None = None) -> Section:  # fmt: skip
    """The suite, the goals and the per-iteration line."""
    sec = Section("Mesquite side by side (issue 29)")
    if not peers.have("gmsh"):
        sec.lines.append("Not measured: needs gmsh (`pip install -e '.[test]'`).")
        return sec
    quick = bool(getattr(cfg, "quick", False))
    driver = driver or _env_path("MESQUITE_DRIVER")
    driver = driver if driver is not None and driver.exists() else None
    meshes = meshes or _env_path("MESQUITE_MESHES")
    sizes = sizes or (10**4, 10**5, 10**6)
    import numba

    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    cases = run_suite(quick, sizes, driver, meshes)
    seconds, load1 = time.perf_counter() - t0, os.getloadavg()[0]
    sec.goals += goals(cases)
    mq = (f"`{driver}`, its wrappers at their defaults (one thread)" if driver else
          "not run (no driver: `benchmarks/mesquite/README.md`, `--mesquite` or "
          "`MESQUITE_DRIVER`)")  # fmt: skip
    sec.lines += [
        "Meshes, each written as one legacy VTK file that both tools read: Mesquite's "
        "public `meshFiles/3D/vtk` (" + ", ".join(f"`{n}`" for n in MESQUITE_FILES) + "; "
        "its untangled tet and hex volume files with free nodes, and its one mixed file, which "
        "is tangled) and gmsh spheres (`tet_sphere`, `hex_sphere`), their interior nodes moved "
        f"by up to {DISTORT:g} × their shortest edge (`distort_interior`, seed {SEED}, every "
        "cell still valid). The boundary (skin) is held by both tools. Mesquite runs "
        "`ShapeImprovementWrapper` (`shape`) and `LaplaceWrapper` (`laplace`), with "
        "`UntangleWrapper` (beta) before each on a tangled mesh.",
        "",
        f"Mesquite: {mq}. hepsmooth: every default but the method (boundary and region "
        f"interfaces held, `layers=\"auto\"`), {numba.get_num_threads()} numba thread(s), "
        "the CLI too (`NUMBA_NUM_THREADS`). Times: `optimisation / smooth_mesh`: Mesquite's "
        "CPU seconds in its wrappers, hepsmooth's warm in-process wall (best of 3 below "
        "50 000 cells); `process wall`: the whole process on the same legacy VTK file (read, "
        "smooth, write), hepsmooth's `hepsmooth smooth` with a warm numba cache (best of 3 "
        "below 50 000 cells; above 500 000 for getme only). IMR: inverse mean ratio (1 "
        "ideal, larger worse) over the free cells, by one NumPy function "
        "(`inverse_mean_ratio`) on both outputs; `min SJ`: VTK's scaled Jacobian over all "
        "cells; `held nodes moved`: the largest move of a held node over the bounding box's "
        f"diagonal. This run: {seconds / 60:.1f} min, {cpu_line()}, load average "
        f"{load0:.1f} at its start and {load1:.1f} at its end.",
        "",
        *table(HEADER, table_rows(cases), "lllrrrrrrlrl"),
        "",
    ]  # fmt: skip
    agree = imr_agreement(cases)
    if agree is not None:
        sec.lines += [
            "Check of the measure: on Mesquite's outputs, our IMR avg and max agree with "
            f"Mesquite's own free-cell report to {agree:.1e} (relative).",
            "",
        ]
    per = per_iteration(cases)
    if per:
        n0 = min(per)
        text = ", ".join(
            f"{per[n] * 1e9:.0f} ns at {n} tets"
            + ("" if n == n0 else f" ({per[n] / per[n0]:.2f}×)")
            for n in sorted(per)
        )
        sec.lines += [
            "Per-iteration overhead: `getme-simultaneous` in-process time / (iterations × "
            f"cells) on the tet spheres: {text} (goal ≤ 1.5× the smallest's; the call's setup "
            "and quality passes included).",
            "",
        ]
    sec.lines += ["Goals of this section:", "",
                  *table(["goal", "bound", "measured", "verdict", "note"],
                         [[g.name, f"{g.op} {g.bound:g}", fmt(g.measured, 3), g.verdict,
                           g.detail] for g in sec.goals], "lrrll")]  # fmt: skip
    return sec


def cpu_line() -> str:
    """The CPU as ``lscpu`` names it: model, family/model, cores, AVX-512 or not."""
    info: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:
        return workloads.cpu_model()
    avx = "AVX-512" if "avx512f" in info.get("flags", "").split() else "AVX2, no AVX-512"
    return (f"{workloads.cpu_model()} (family {info.get('cpu family', '?')}, model "
            f"{info.get('model', '?')}; {avx}), {os.cpu_count()} cores")  # fmt: skip


def _env_path(name: str) -> Path | None:
    value = os.environ.get(name)
    return Path(value) if value else None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="tiny gmsh meshes (checks the script)")
    p.add_argument("--mesquite", type=Path, help="Mesquite driver (benchmarks/mesquite)")
    p.add_argument("--mesquite-meshes", type=Path, help="folder holding Mesquite's meshFiles")
    p.add_argument("--sizes", type=float, nargs="+", help="gmsh cell counts (default 1e4 1e5 1e6)")
    p.add_argument("--threads", type=int, default=2, help="numba threads (default 2)")
    p.add_argument("--output", help="write the section here (default: stdout)")
    args = p.parse_args(argv)
    sizes = tuple(int(s) for s in args.sizes) if args.sizes else None
    with workloads.numba_threads(args.threads):
        sec = mesquite_section(argparse.Namespace(quick=args.quick), args.mesquite,
                               args.mesquite_meshes, sizes)  # fmt: skip
    emit("\n".join(sec.markdown()) + "\n", args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

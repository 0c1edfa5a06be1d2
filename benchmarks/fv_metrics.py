"""The finite-volume metrics (docs/spec.md §9.3): the kernels against the NumPy reference.

Two meshes: a hexahedral grid of unit cubes with every node moved at random by up to 0.15
(about 10^6 cells), and the median dual of a Kuhn-tet grid (about 10^5 polyhedra of ~135
faces each: a 10^6-cell dual has ~7·10^7 faces, more memory than the shared 2-core
machine gives one helper). Each row times one stage on the same face table: the kernels
(``hepsmooth.kernels.metrics.finite_volume``; best of ``REPEATS`` after a warm-up call, so
compilation is not counted) and ``hepsmooth.testing.reference_fv`` (one call). The face
table and the cell -> face CSR are built once, outside the timings, and timed apart.

::

    python benchmarks/fv_metrics.py            # prints the section's markdown
    python benchmarks/fv_metrics.py --quick    # small meshes (checks the script)
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import time

import numba
import numpy as np

from hepsmooth.kernels.metrics import finite_volume as K
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.facetable import face_table
from hepsmooth.mesh.metrics.finite_volume import cell_faces, kernel_faces
from hepsmooth.testing import reference_fv as R
from hepsmooth.testing.samples import layered_block

HEX_N, QUICK_HEX_N = 100, 8  # n^3 hexahedra
DUAL_N, QUICK_DUAL_N = 46, 5  # (n + 1)^3 dual cells
REPEATS = 3
THREADS = 2


def _hex_grid(n: int):
    mesh = layered_block(n, ("hexahedron",) * n)
    rng = np.random.default_rng(0)
    return mesh.with_points(mesh.points + rng.uniform(-0.15, 0.15, mesh.points.shape))


def _dual(n: int):
    mesh = layered_block(n, ("tetra",) * n)
    rng = np.random.default_rng(0)
    points = mesh.points + rng.uniform(-0.1, 0.1, mesh.points.shape)
    return median_dual(points, mesh.cells("tetra"))


def _best(call, repeats: int = REPEATS) -> float:
    call()  # warm-up: compile or load from the cache
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        call()
        times.append(time.perf_counter() - t)
    return min(times)


def _once(call) -> float:
    t = time.perf_counter()
    call()
    return time.perf_counter() - t


def measure(mesh, dtype=np.float64) -> dict[str, float]:
    """Seconds per stage: kernels (``k_*``) and reference (``r_*``)."""
    out: dict[str, float] = {}
    t = time.perf_counter()
    table = face_table(mesh)
    out["face_table"] = time.perf_counter() - t
    t = time.perf_counter()
    CF = cell_faces(table, mesh.num_cells)
    out["cell_faces"] = time.perf_counter() - t
    out["faces"], out["cells"] = table.num_faces, mesh.num_cells
    P = np.ascontiguousarray(mesh.points, dtype=dtype)
    F = kernel_faces(table)
    nf, nc = table.num_faces, mesh.num_cells
    G = K.FaceGeometry(np.empty((nf, 3), dtype), np.empty((nf, 3), dtype))
    CG = K.CellGeometry(np.empty((nc, 3), dtype), np.empty(nc, dtype))
    FV = K.FaceValues(*(np.empty(nf, dtype) for _ in K.FaceValues._fields))
    CV = K.CellValues(*(np.empty(nc, dtype) for _ in K.CellValues._fields))
    out["k_face_geometry"] = _best(lambda: K.face_geometry(P, F, G))
    out["k_cell_geometry"] = _best(lambda: K.cell_geometry(CF, G, CG))
    out["k_face_values"] = _best(lambda: K.face_values(P, F, G, CG, FV))
    out["k_cell_values"] = _best(lambda: K.cell_values(F, CF, G, CG, FV, CV))
    out["k_total"] = sum(out[k] for k in list(out) if k.startswith("k_"))
    holder = {}
    out["r_face_geometry"] = _once(lambda: holder.update(fa=R.face_centres_areas(P, table)))
    fc, fa = holder["fa"]
    out["r_cell_geometry"] = _once(lambda: R.cell_centres_volumes(table, fc, fa, nc))
    out["r_total"] = _once(lambda: R.fv_reference(P, table, nc, dtype=dtype))
    ref = R.fv_reference(P, table, nc, dtype=dtype) if nc < 2e5 else None
    if ref is not None:
        worst = max(
            float(np.nanmax(np.abs(getattr(CV, k) - ref[k]) / (np.abs(ref[k]) + 1.0)))
            for k in K.CellValues._fields
        )
        out["max_rel_diff"] = worst
    return out


def _cpu() -> str:
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    except OSError:
        return platform.processor() or "unknown CPU"
    info = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    name = info.get("Model name", "unknown CPU").strip()
    return f"{name}, {info.get('CPU(s)', '?').strip()} CPUs"


def _ms(s: float) -> str:
    return f"{1000 * s:,.0f}" if s >= 0.01 else f"{1000 * s:.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    numba.set_num_threads(min(THREADS, numba.config.NUMBA_NUM_THREADS))
    hex_n = QUICK_HEX_N if args.quick else HEX_N
    dual_n = QUICK_DUAL_N if args.quick else DUAL_N
    rows = []
    for name, make in (
        (f"hex grid {hex_n}³", lambda: _hex_grid(hex_n)),
        (f"median dual of {dual_n}³ Kuhn cubes", lambda: _dual(dual_n)),
    ):
        mesh = make()
        for dtype in (np.float64, np.float32):
            rows.append((name, np.dtype(dtype).name, measure(mesh, dtype)))
    print("### Finite-volume metrics\n")
    print(
        f"`python benchmarks/fv_metrics.py` on {_cpu()}, numba {numba.__version__}, "
        f"{numba.get_num_threads()} threads; kernels best of {REPEATS} after a warm-up, the "
        "NumPy reference (`hepsmooth.testing.reference_fv`) one call. Milliseconds.\n"
    )
    print(
        "| mesh | dtype | cells | faces | face geometry k / ref | cell geometry k / ref "
        "| face values k | cell values k | all kernels | whole reference | speed-up "
        "| face table | cell→face CSR |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, dtype, m in rows:
        print(
            f"| {name} | {dtype} | {m['cells']:,} | {m['faces']:,} "
            f"| {_ms(m['k_face_geometry'])} / {_ms(m['r_face_geometry'])} "
            f"| {_ms(m['k_cell_geometry'])} / {_ms(m['r_cell_geometry'])} "
            f"| {_ms(m['k_face_values'])} | {_ms(m['k_cell_values'])} "
            f"| {_ms(m['k_total'])} | {_ms(m['r_total'])} "
            f"| ×{m['r_total'] / m['k_total']:.0f} "
            f"| {_ms(m['face_table'])} | {_ms(m['cell_faces'])} |"
        )
    diffs = [(n, d, m["max_rel_diff"]) for n, d, m in rows if "max_rel_diff" in m]
    if diffs:
        print()
        for n, d, x in diffs:
            print(f"- {n}, {d}: largest |kernel − reference| / (|reference| + 1) = {x:.1e}")


if __name__ == "__main__":
    main()

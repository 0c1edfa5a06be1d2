"""Beyond one machine's memory: a batch streamed from zarr, and a mesh smoothed in parts.

* **Streamed batch**: ``N`` float32 heptahedra (10^8, 8.4 GB: more than the memory limit
  the streaming process runs under) in an uncompressed zarr store; the disk's read speed
  is measured first (page cache dropped), then one ``hepsmooth.dask.transform`` step
  (decomposition GETMe) reads the store and writes a new one, in a fresh process under
  ``RLIMIT_AS``, on Dask's local threads (one per core, numba 1 thread each). Reported:
  time, throughput as a fraction of the read speed, the process's peak RSS; ``smooth``
  (until regular) on the first 10^6 elements for its rate.
* **Partitioned mesh**: a distorted heptahedral honeycomb of ~10^6 cells smoothed with
  GETMe simultaneous by ``hepsmooth.smooth_mesh`` (one process, 2 numba threads) and by
  ``hepsmooth.dask.smooth_mesh`` on 1 and 2 single-threaded workers: time, the workers'
  peak RSS, bytes of shared-node sums per iteration, the largest difference in the nodes.
* **Communication model**: shared nodes of the RCB partition of that honeycomb for 2-64
  parts, fitted to ``S = c · k^(1/3) · n^(2/3)``, and what it predicts for 10^9 cells.

::

    python benchmarks/dask_scale.py           # the section's markdown (~10 min, 2 cores)
    python benchmarks/dask_scale.py --quick   # small sizes (checks the script)

Also a section of ``compare.py`` (``--sections dask``).
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import workloads
from sections import Goal, Section, fmt, section_main, table

import hepsmooth as hs

HERE = Path(__file__).resolve().parent
STREAM_N, QUICK_STREAM_N = 10**8, 10**6
CHUNK = 1 << 18  # elements per zarr chunk (22 MB of float32 heptahedra)
SMOOTH_N = 10**6
MESH_CELLS, QUICK_MESH_CELLS = 10**6, 2 * 10**4
#: The streaming process's address-space limit, GB (below the store's 8.4 GB).
AS_LIMIT_GB = 6.0
STREAM_GOAL = 50.0  # percent of the disk's read speed


def _vmhwm_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return float(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _drop_caches() -> bool:
    """Empty the page cache (root on Linux), so reads come from the disk."""
    try:
        subprocess.run(["sync"], check=True)
        Path("/proc/sys/vm/drop_caches").write_text("3")
        return True
    except OSError:
        return False


def _make_store(path: Path, n: int) -> float:
    """Write ``n`` noisy float32 heptahedra to an uncompressed zarr store; seconds."""
    import dask.array as da
    import zarr

    t0 = time.perf_counter()
    rng = da.random.default_rng(0)
    base = hs.elements.regular_pyramid().astype(np.float32)
    X = (base + 0.2 * rng.standard_normal((n, 7, 3), chunks=(CHUNK, 7, 3))).astype(np.float32)
    if hasattr(zarr, "create_array"):  # zarr 3
        store = zarr.create_array(str(path), shape=X.shape, chunks=(CHUNK, 7, 3),
                                  dtype=np.float32, compressors=None)  # fmt: skip
    else:
        store = zarr.open_array(str(path), mode="w", shape=X.shape, chunks=(CHUNK, 7, 3),
                                dtype=np.float32, compressor=None)  # fmt: skip
    da.store(X, store, lock=False)
    return time.perf_counter() - t0


def _read_speed(path: Path) -> tuple[float, bool]:
    """GB/s of reading the whole store once (after dropping the page cache)."""
    import dask.array as da

    dropped = _drop_caches()
    t0 = time.perf_counter()
    da.from_zarr(str(path)).sum(dtype=np.float64).compute()
    size = sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
    return size / 1e9 / (time.perf_counter() - t0), dropped


def _stream_child(src: str, dst: str, limit_gb: float) -> None:
    """In the child process: one transform step, store to store, under RLIMIT_AS."""
    limit = int(limit_gb * 1024**3)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import hepsmooth.dask as hd

    warm = hs.elements.regular_pyramid()[None].astype(np.float32).repeat(8, 0)
    hs.transform(warm)  # the kernel, loaded before timing
    _drop_caches()
    t0 = time.perf_counter()
    hd.save_batch(hd.transform(hd.open_batch(src)), dst)
    print(json.dumps({"seconds": time.perf_counter() - t0, "peak_mb": _vmhwm_mb()}))


def _stream(src: Path, dst: Path, limit_gb: float) -> dict[str, Any]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--stream-child", str(src), str(dst),
           str(limit_gb)]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"streaming run failed: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _copy_seconds(src: Path, dst: Path) -> float:
    """Seconds of copying the store with no computation (the same threads): the I/O floor."""
    import dask.array as da

    from hepsmooth.dask.batches import run_job

    _drop_caches()
    t0 = time.perf_counter()
    run_job(da.from_zarr(str(src)).to_zarr(str(dst), overwrite=True, compute=False), None, False)
    return time.perf_counter() - t0


def _smooth_rate(src: Path, n: int) -> float:
    """Elements per second of ``hepsmooth.dask.smooth`` on the store's first ``n``."""
    import hepsmooth.dask as hd

    X = hd.open_batch(src)[:n]
    hd.smooth(X[:1000]).compute()
    t0 = time.perf_counter()
    hd.smooth(X).compute()
    return n / (time.perf_counter() - t0)


def stream_part(quick: bool) -> tuple[list[str], list[Goal]]:
    n = QUICK_STREAM_N if quick else STREAM_N
    folder = Path(tempfile.mkdtemp(prefix="hepsmooth-stream-"))
    try:
        src, dst = folder / "in.zarr", folder / "out.zarr"
        make = _make_store(src, n)
        size = sum(f.stat().st_size for f in src.rglob("*") if f.is_file()) / 1e9
        speed, dropped = _read_speed(src)
        run = _stream(src, dst, AS_LIMIT_GB)
        shutil.rmtree(dst, ignore_errors=True)
        copy = _copy_seconds(src, dst)
        rate = _smooth_rate(src, min(SMOOTH_N, n))
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    through = size / run["seconds"]
    pct = 100 * through / speed
    rows = [
        ["store", f"{n:.0e} float32 heptahedra, {size:.2f} GB, chunks of {CHUNK} elements, "
                  f"written in {make:.0f} s"],
        ["disk read speed", f"{speed:.2f} GB/s" + ("" if dropped else " (page cache kept)")],
        ["copy store → store (no computation)", f"{copy:.1f} s: {size / copy:.2f} GB/s read "
                                                f"and written: the I/O floor"],
        ["`transform` store → store", f"{run['seconds']:.1f} s: {through:.2f} GB/s read "
                                      f"({pct:.0f} % of the read speed, "
                                      f"{100 * copy / run['seconds']:.0f} % of the copy's)"],
        ["peak RSS of that process", f"{run['peak_mb']:.0f} MB (address space limited to "
                                     f"{AS_LIMIT_GB:g} GB)"],
        ["`smooth` until regular", f"{rate:.3g} elements/s (first {min(SMOOTH_N, n):.0e}); "
                                   f"{n / rate / 3600:.1f} h for the whole store"],
    ]  # fmt: skip
    lines = table(["streamed batch", "measured"], rows)
    goals = [
        Goal("transform streamed from zarr: % of the disk read speed", pct, ">=", STREAM_GOAL),
        Goal("peak RSS of the 8.4 GB stream (MB)", run["peak_mb"], "<=", AS_LIMIT_GB * 1024),
    ]
    return lines, goals


def _worker_peak() -> float:
    return _vmhwm_mb()


def _reset_peak() -> None:
    """A new peak from now on (writing 5 to ``/proc/self/clear_refs`` resets ``VmHWM``): the
    workers' earlier peak is their kernels' compilation, not the run."""
    Path("/proc/self/clear_refs").write_text("5")


def mesh_part(quick: bool) -> tuple[list[str], dict[str, Any]]:
    import distributed

    import hepsmooth.dask as hd

    mesh = workloads.honeycomb_of(QUICK_MESH_CELLS if quick else MESH_CELLS)
    hs.smooth_mesh(hs.honeycomb(2, 2, 1, distort=0.2), "getme-simultaneous")  # warm
    t0 = time.perf_counter()
    single, si = hs.smooth_mesh(mesh, "getme-simultaneous", return_info=True)
    single_s = time.perf_counter() - t0
    rows = [["one process (2 numba threads)", fmt(single_s, 1), "—", str(si.iterations), "—",
             "—"]]  # fmt: skip
    measured = {}
    for parts in (1, 2):
        with distributed.LocalCluster(n_workers=parts, threads_per_worker=1, processes=True,
                                      dashboard_address=":0") as cluster, \
                distributed.Client(cluster) as client:  # fmt: skip
            hd.smooth_mesh(hs.honeycomb(2, 2, 1, distort=0.2), parts, client,
                           "getme-simultaneous")  # warm the workers  # fmt: skip
            client.run(_reset_peak)
            base = client.run(_worker_peak)
            t0 = time.perf_counter()
            split, pi = hd.smooth_mesh(mesh, parts, client, "getme-simultaneous",
                                       return_info=True)  # fmt: skip
            seconds = time.perf_counter() - t0
            peaks = client.run(_worker_peak)
            growth = max(peaks[w] - base[w] for w in peaks)
        diff = float(np.abs(split.points - single.points).max())
        measured[parts] = pi.exchanged_bytes
        rows.append([f"{parts} worker{'s' if parts > 1 else ''} (1 thread each)",
                     f"{seconds:.1f} ({pi.setup_seconds:.1f} setup)",
                     f"{max(peaks.values()):.0f} (+{growth:.0f})", str(pi.iterations),
                     f"{pi.exchanged_bytes:,}", f"{diff:.1e}"])  # fmt: skip
    head = ["run", "seconds (of which setup)", "peak RSS per worker, MB (growth in the run)",
            "iterations",
            "bytes exchanged / iteration", "max |Δ node| vs one process"]  # fmt: skip
    text = [f"GETMe simultaneous on a distorted honeycomb of {mesh.num_cells} cells "
            f"({mesh.num_points} nodes):", "", *table(head, rows, "lrrrrr")]  # fmt: skip
    t_cell = single_s / max(si.iterations, 1) / mesh.num_cells
    return text, {"mesh": mesh, "bytes": measured, "t_cell": t_cell}


#: A worker's network bandwidth for the model, bytes/s (10 Gbit/s Ethernet).
BANDWIDTH = 1.25e9


def model_part(measured: dict[int, int], t_cell: float, quick: bool) -> list[str]:
    """Shared nodes of RCB partitions of a cube of honeycomb vs parts, fitted to
    ``S = c · k^a · n^(2/3)``, and what that predicts for 10^9 cells."""
    from hepsmooth.dask.meshes import split
    from hepsmooth.mesh.arrays import mesh_arrays

    side = 12 if quick else 52  # about 7 side^3 cells: 10^6 at 52
    cube = hs.honeycomb(side, side, side)
    A = mesh_arrays(cube)
    ks = np.array([2, 4, 8, 16, 32, 64])
    shared = np.array([sum(len(s) for s in split(A, cube.points, int(k))[3]) for k in ks])
    n = cube.num_points
    a, log_c = np.polyfit(np.log(ks), np.log(shared / n ** (2 / 3)), 1)
    c = float(np.exp(log_c))
    rows = [[str(k), f"{s:,}", f"{c * k**a * n ** (2 / 3):,.0f}", f"{64 * s:,}"]
            for k, s in zip(ks, shared, strict=True)]  # fmt: skip
    big = 10**9 * n / cube.num_cells  # nodes of a 10^9-cell honeycomb cube
    per_part = {k: 64 * c * k**a * big ** (2 / 3) / k for k in (64, 1024, 16384)}
    cells_big = 10**9
    crossover = float((t_cell * BANDWIDTH * cells_big / (64 * c * big ** (2 / 3))) ** (1 / a))
    return [
        f"Shared nodes of the recursive-coordinate-bisection partition of a {side}³ honeycomb"
        f" cube ({cube.num_cells} cells, {n} nodes); a shared node sends 4 float64 up and gets"
        f" 4 back, 64 bytes per iteration. Fit S = c · k^a · n^(2/3): c = {c:.2f}, a = {a:.2f}"
        " (a surface law gives a = 1/3):",
        "",
        *table(["parts k", "shared node copies S", "fit", "bytes / iteration"], rows, "rrrr"),
        "",
        f"The 2-part run above (a slab-shaped honeycomb) exchanged {measured.get(2, 0):,} bytes"
        " per iteration (`MeshInfo.exchanged_bytes`).",
        "",
        f"**10^9 cells** ({big:.2e} nodes): per iteration and part, "
        + ", ".join(f"{v / 1e6:.1f} MB at k = {k}" for k, v in per_part.items())
        + ", against n/k cells of work. Communication per part falls as k^(a-1), work as"
        " 1/k, so the exchange takes over when 64 · c · k^a · n^(2/3) / k / B ≥ t_cell · n/k,"
        " i.e. when k^a ≥ t_cell · B · n^(1/3) / (64 c) (B: a worker's bandwidth; t_cell: the"
        " time per cell per iteration, measured above).",
        "",
        f"With t_cell = {t_cell * 1e9:.0f} ns (one process above, per cell and iteration, 2"
        f" threads) and B = {BANDWIDTH / 1e9:g} GB/s (10 Gbit/s), the exchange equals the"
        f" work at k ≈ {crossover:,.0f} parts ({10**9 / crossover:,.0f} cells per part); below"
        " that, computation dominates. Latency (a few round trips per iteration: sums, the"
        " reset rounds, the reductions) adds a fixed cost per iteration that the client's"
        " orchestration pays k times.",
    ]


def dask_section(cfg: Any) -> Section:
    quick = bool(getattr(cfg, "quick", False))
    sec = Section("Beyond one machine: Dask batches and partitioned meshes (issue 14)")
    stream_lines, goals = stream_part(quick)
    mesh_lines, m = mesh_part(quick)
    sec.lines += [f"CPU: {workloads.cpu_model()}, {os.cpu_count()} cores.", "", *stream_lines,
                  "", *mesh_lines, "", *model_part(m["bytes"], m["t_cell"], quick)]  # fmt: skip
    sec.goals += goals
    return sec


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--stream-child":
        _stream_child(sys.argv[2], sys.argv[3], float(sys.argv[4]))
        raise SystemExit(0)
    raise SystemExit(section_main(dask_section, __doc__))

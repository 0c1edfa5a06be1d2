"""Element-kernel sections of the comparison report: kernels, VTK's tet shape, scaling.

Each ``*_section(cfg)`` measures in one run and returns a :class:`sections.Section`;
``cfg`` is ``compare.py``'s :class:`compare.Config`.
"""

from __future__ import annotations

import numpy as np
import plots
import simd
import workloads
from compare_meshes import getme_iteration_times
from element_ratios import Row, Setup, best_of, measure_quality, measure_smooth, measure_transform
from sections import Goal, Section, fmt, table
from workloads import METHODS, REFERENCE_QUALITY, numba_threads, power_of_ten

import hepsmooth as hs
from hepsmooth.testing.vtk_oracle import vtk_shape, vtk_tet_grid

#: Kernels of the scaling plot: name -> f(X, out).
SCALING_KERNELS = {
    "transform face-normal": lambda X, out: hs.transform(X, "face-normal", out=out),
    "transform decomposition": lambda X, out: hs.transform(X, "decomposition", sigma=0.1, out=out),
    "energy": lambda X, out: hs.energy(X),
    "mean_ratio": lambda X, out: hs.mean_ratio(X),
}


#: Bound on transform time / np.copyto: 2, and 1.5 for the light ones and decomposition GETMe.
TRANSFORM_BOUND = {"apex": 1.5, "decomposition": 1.5, "apex-centroid-fixed-base": 1.5}


# -- kernels vs NumPy and np.copyto ---------------------------------------------------------


def kernels_section(cfg) -> Section:
    """Every kernel vs its NumPy reference and ``np.copyto``; throughput; the kernel goals."""
    X = workloads.distorted_heptahedra(cfg.n, np.float64)
    ref_n = min(cfg.n, cfg.reference_n)
    s = Setup(X, workloads.preallocated_like(X), X[:ref_n], cfg.k, cfg.k_ref)
    with numba_threads(cfg.threads):
        rows = [row for m in METHODS for row in measure_transform(s, m)]
        rows += [measure_quality(s, name) for name in REFERENCE_QUALITY]
        smooth_row, notes = measure_smooth(
            cfg.smooth_n, min(cfg.smooth_n, cfg.smooth_numpy_n), np.float64, cfg.k_smooth, 1
        )
    rows.append(smooth_row)
    sec = Section("Element kernels vs NumPy and the memory-bandwidth floor")
    sec.lines += [
        f"{power_of_ten(cfg.n)} distorted heptahedra (regular hexagonal pyramid + Gaussian node "
        f"noise {workloads.NOISE}), float64, {cfg.threads} numba threads; best of {cfg.k} "
        f"interleaved repetitions (NumPy reference: {cfg.k_ref}, on the first "
        f"{power_of_ten(ref_n)} elements, scaled per element). `smooth`: "
        f"{power_of_ten(cfg.smooth_n)} elements to tol 1e-6. Baseline: `np.copyto` into a "
        "preallocated array (`np.copy` for allocating transforms), what reading the input "
        "and writing an array of its size costs at least.",
        "",
        *table(
            ["kernel", "time [ms]", "elements/s", "/ baseline", "NumPy [ms]", "NumPy / kernel"],
            [_kernel_row(r, cfg.n if r.kernel != "smooth" else cfg.smooth_n) for r in rows],
            "lrrrrr",
        ),
        "",
        *[f"- {n}" for n in notes],
    ]
    sec.goals += _kernel_goals(rows)
    sec.figures.append(plots.kernel_ratios(cfg.figures, rows))
    sec.lines += ["", f"![kernel ratios]({cfg.figure_link(sec.figures[-1])})"]
    return sec


def _kernel_row(r: Row, n: int) -> list[str]:
    numpy = None if r.t_numpy is None else r.t_numpy * 1e3
    return [
        r.kernel,
        fmt(r.t_kernel * 1e3),
        f"{n / r.t_kernel:.3g}",
        fmt(r.ratio("kernel / baseline"), 1),
        fmt(numpy, 0),
        fmt(r.ratio("numpy / kernel"), 1),
    ]


def _kernel_goals(rows: list[Row]) -> list[Goal]:
    by = {r.kernel: r for r in rows}
    goals = []
    for m in METHODS:
        out, alloc = by[f"transform {m} (out)"], by[f"transform {m} (alloc)"]
        goals.append(
            Goal(
                f"transform {m}: time / np.copyto",
                out.ratio("kernel / baseline"),
                "<=",
                TRANSFORM_BOUND.get(m, 2.0),
                "into a preallocated out",
            )
        )
        goals.append(
            Goal(
                f"transform {m}: NumPy / kernel",
                alloc.ratio("numpy / kernel"),
                ">=",
                25.0,
                "allocating its result",
            )
        )
    for name in ("energy", "mean_ratio"):
        goals.append(Goal(f"{name}: NumPy / kernel", by[name].ratio("numpy / kernel"), ">=", 30))
    return goals


# -- mean_ratio vs VTK's tet shape ------------------------------------------------------------


def vtk_section(cfg) -> Section:
    """``mean_ratio``/``energy`` vs VTK's tet shape on the same BDAMe tets: values and time."""
    H = workloads.distorted_heptahedra(cfg.vtk_n, np.float64)
    T = np.ascontiguousarray(hs.decompose(H).reshape(-1, 4, 3))
    grid = vtk_tet_grid(T)
    ours, theirs = hs.tet_mean_ratio(T), vtk_shape(grid)
    positive = ours > 0  # VTK scores inverted tets by its own convention; hepsmooth gives 0
    dev = float(np.max(np.abs(ours[positive] - theirs[positive])))
    per_element = theirs.reshape(len(H), -1)
    ok = positive.reshape(len(H), -1).all(axis=1)
    dev_elem = float(np.max(np.abs(hs.mean_ratio(H)[ok] - per_element[ok].mean(axis=1))))
    with numba_threads(cfg.threads):
        t = best_of(
            {
                "VTK": (lambda: vtk_shape(grid), cfg.k_ref),
                "hs.mean_ratio(H)": (lambda: hs.mean_ratio(H), cfg.k),
                "hs.energy(H)": (lambda: hs.energy(H), cfg.k),
                "hs.tet_mean_ratio(T)": (lambda: hs.tet_mean_ratio(T), cfg.k),
            }
        )
    sec = Section("Mean ratio vs VTK's tet shape metric")
    sec.lines += [
        f"{power_of_ten(cfg.vtk_n)} distorted heptahedra, their {len(T)} BDAMe tets as a VTK "
        f"grid; `vtkMeshQuality` with `SetTetQualityMeasureToShape` (Verdict's shape = the "
        f"mean ratio); {cfg.threads} numba threads. VTK computes one value per tet; hepsmooth's "
        "`mean_ratio(H)` decomposes each heptahedron into its six tets itself and averages.",
        "",
        f"- values: max |hepsmooth − VTK| = {dev:.1e} over the {int(positive.sum())} positive "
        f"tets; element means (valid elements) agree to {dev_elem:.1e}",
        "",
        *table(
            ["computation", "time [ms]", "VTK / hepsmooth"],
            [[k, fmt(v * 1e3), fmt(t["VTK"] / v, 1)] for k, v in t.items()],
            "lrr",
        ),
        "",
        "VTK has no BDAMe energy; `energy` is timed against the same VTK shape pass as the "
        "nearest equivalent (one value per tet from the same geometry).",
    ]
    agree = 1.0 if dev <= 1e-12 and dev_elem <= 1e-12 else 0.0
    sec.goals += [
        Goal("mean_ratio values == VTK shape (1 = to 1e-12)", agree, ">=", 1.0, f"{dev:.1e}"),
        Goal("mean_ratio: VTK / hepsmooth", t["VTK"] / t["hs.mean_ratio(H)"], ">=", 20.0),
        Goal("energy: VTK shape / hepsmooth energy", t["VTK"] / t["hs.energy(H)"], ">=", 20.0),
    ]
    return sec


# -- SIMD across elements ---------------------------------------------------------------------


def simd_section(cfg) -> Section:
    """Packed instructions and throughput of the element kernels, this CPU vs AVX2 only."""
    runs = {
        "native": simd.fresh_measure(n=cfg.n),
        "AVX2": simd.fresh_measure(simd.avx2_env(), cfg.n),
    }
    native, avx2 = runs["native"], runs["AVX2"]
    rows = native["kernels"]
    wide = sum(r.get("packed512", 0) for r in rows) > sum(r.get("packed256", 0) for r in rows)
    lanes = "512-bit (8 float64 / 16 float32 lanes)" if wide else "256-bit (4 / 8 lanes)"
    sec = Section("SIMD across elements")
    sec.lines += [
        "The element kernels work on blocks of 64 elements transposed to coordinate rows, the "
        "innermost loop over the block (docs/simd.md). `benchmarks/simd.py` compiles them "
        "afresh (an empty numba cache) for two targets, this CPU and an AVX2-only one "
        "(`NUMBA_CPU_NAME=haswell`, this CPU's features without AVX-512), counts the packed "
        "floating-point arithmetic in the generated assembly (instructions on 128/256/512-bit "
        "registers) against the scalar one, and times every kernel against `np.copyto` on "
        f"{power_of_ten(cfg.n)} heptahedra, float64 and float32, {cfg.threads} threads, "
        "interleaved.",
        "",
        f"- this CPU: `{native['isa']['cpu']}`, {native['isa']['vector ISA']}; numba's LLVM "
        f"mostly uses {lanes} vectors on it",
        f"- AVX2 run: `{avx2['isa']['cpu']}`, {avx2['isa']['vector ISA']}",
        "",
        *table(
            [
                "kernel",
                "dtype",
                "packed 256 (this CPU)",
                "packed 512",
                "scalar",
                "packed 256 (AVX2)",
            ],
            [
                [
                    a["kernel"],
                    a["dtype"],
                    a.get("packed256", 0),
                    a.get("packed512", 0),
                    a["scalar"],
                    b.get("packed256", 0),
                ]
                for a, b in zip(native["kernels"], avx2["kernels"], strict=True)
            ],
            "llrrrr",
        ),
        "",
        *table(
            [
                "kernel",
                "f64 / copyto",
                "f32 / copyto",
                "f64 / f32",
                "AVX2: f64 / copyto",
                "AVX2: f32 / copyto",
                "AVX2: f64 / f32",
            ],
            [
                [
                    k,
                    fmt(a["float64"], 2),
                    fmt(a["float32"], 2),
                    fmt(a["f64 / f32"], 2),
                    fmt(b["float64"], 2),
                    fmt(b["float32"], 2),
                    fmt(b["f64 / f32"], 2),
                ]
                for (k, a), b in zip(
                    native["throughput"].items(), avx2["throughput"].values(), strict=True
                )
            ],
            "lrrrrrr",
        ),
    ]
    for name, run in runs.items():
        worst = min(run["throughput"].items(), key=lambda kv: kv[1]["f64 / f32"])
        sec.goals.append(
            Goal(
                f"float32 / float64 throughput, {name} target (smallest over kernels)",
                worst[1]["f64 / f32"],
                ">=",
                1.7,
                worst[0],
            )
        )
    return sec


# -- scaling ----------------------------------------------------------------------------------


def scaling_section(cfg) -> Section:
    """Time vs N and 1 -> 2 thread speed-up of the main kernels and the mesh iteration."""
    threads = workloads.available_threads((1, cfg.threads))
    times: dict[str, dict[int, list[float]]] = {}
    for n in cfg.scaling_sizes:
        X = workloads.distorted_heptahedra(n, np.float64)
        out = workloads.preallocated_like(X)
        mesh = workloads.honeycomb_of(n)
        for name, fn in SCALING_KERNELS.items():
            for th in threads:
                with numba_threads(th):
                    t = best_of(
                        {name: (lambda fn=fn, X=X, out=out: fn(X, out), cfg.k)}, cfg.scaling_time
                    )
                times.setdefault(name, {}).setdefault(n, []).append(t[name])
        for th in threads:
            with numba_threads(th):
                t_it = getme_iteration_times(mesh, cfg.k_mesh, with_reference=False)[0]
            times.setdefault("mesh GETMe iteration", {}).setdefault(n, []).append(t_it)
    sec = Section("Scaling: time vs N, 1 and 2 threads")
    rows = []
    for name, by_n in times.items():
        for n, ts in by_n.items():
            speedup = ts[0] / ts[-1] if len(ts) > 1 else float("nan")
            rows.append([name, power_of_ten(n), *(fmt(x * 1e3, 3) for x in ts), fmt(speedup)])
    sec.lines += [
        "Element kernels on N distorted heptahedra (float64); mesh iteration on a distorted "
        "honeycomb of about N cells (docs/spec.md §4 steps 1-3 + quality, boundary fixed). "
        "Best of repetitions; times in ms.",
        "",
        *table(
            ["kernel", "N", *(f"{th} thread(s) [ms]" for th in threads), "speed-up"],
            rows,
            "lr" + "r" * (len(threads) + 1),
        ),
        "",
        *_slopes(times),
    ]
    sec.figures.append(plots.scaling(cfg.figures, times, threads))
    sec.lines += ["", f"![scaling]({cfg.figure_link(sec.figures[-1])})"]
    return sec


def _slopes(times: dict[str, dict[int, list[float]]]) -> list[str]:
    """Fitted exponent b of t ∝ N^b over the two largest sizes (1 = linear)."""
    lines = []
    for name, by_n in times.items():
        ns = sorted(by_n)[-2:]
        if len(ns) == 2:
            t0, t1 = by_n[ns[0]][-1], by_n[ns[1]][-1]
            b = np.log(t1 / t0) / np.log(ns[1] / ns[0])
            lines.append(f"- {name}: t ∝ N^{b:.2f} between N = {ns[0]} and {ns[1]}")
    return lines

"""Side-by-side benchmark report: hepsmooth vs NumPy, VTK, meshio, gmsh, Mmg, a global optimum.

Regenerates ``docs/benchmarks.md`` and its figures (``docs/figures/bench_*.png``)
from scratch, every ratio measured in the same run::

    pip install -e '.[test]'           # gmsh, mmgpy, scipy, matplotlib, pyvista
    python benchmarks/compare.py       # ~15 min on 2 cores
    python benchmarks/compare.py --quick --output /tmp/b.md   # small sizes, ~1 min

Sections: element kernels vs NumPy and ``np.copyto``; ``mean_ratio`` vs VTK's
tet shape; one GETMe mesh iteration vs NumPy; VTU I/O vs VTK/pyvista/meshio;
mesh smoothing vs gmsh's optimizers, Mmg and the smart Laplacian; the same on
external gmsh meshes of every cell type (``external_meshes.py``); boundary
sliding on the smooth and the faceted surface, with ``preserve_volume``, vs the fixed
boundary and Mmg, measured from the exact geometry (``boundary_sliding.py``); planar polygon
and surface meshes vs gmsh's 2-D optimizers, pyvista and Mesquite's published results
(``surfaces.py``); every mesh
method on a
distorted median dual and prism honeycomb (``polyhedra.py``); Mesquite's smoothing wrappers
side by side (``mesquite_smoothing.py``, where its driver is built); a batch streamed from zarr
and a mesh smoothed in parts on Dask (``dask_scale.py``); peak memory of the big
calls (``memory.py``); the quality
ceiling of a global L-BFGS optimization; scaling in N and threads; start-up.
The report ends with the issue's goals, each met or not.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import boundary_sliding
import compare_elements
import compare_meshes
import dask_scale
import element_ratios
import external_meshes
import layers
import memory
import mesquite_smoothing
import numba
import numpy as np
import peers
import polyhedra
import surfaces
import targets
import untangling
import workloads
from sections import Goal, Section, fmt, table

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Config:
    """Sizes and repetitions of one run (defaults: the full report)."""

    output: Path = ROOT / "docs" / "benchmarks.md"
    figures: Path = ROOT / "docs" / "figures"
    threads: int = 2
    n: int = 10**6  # element kernels
    reference_n: int = 10**5  # NumPy references run on the first ones, scaled per element
    k: int = 10
    k_ref: int = 3
    smooth_n: int = 10**5
    smooth_numpy_n: int = 10**4
    k_smooth: int = 3
    vtk_n: int = 10**5
    mesh_sizes: tuple[int, ...] = (10**4, 10**5, 10**6)
    io_sizes: tuple[int, ...] = (10**5, 10**6)
    k_mesh: int = 3
    k_io: int = 10  # VTU timings are the noisiest: more chances to catch a quiet moment
    box_h: float = 0.04  # the gmsh box of the smoother comparison
    optimum_h: tuple[float, ...] = (0.15, 0.04)  # the boxes of the quality ceiling
    distort: float = 0.5
    seed: int = 1
    honeycombs: int = 2
    scaling_sizes: tuple[int, ...] = (10**3, 10**4, 10**5, 10**6)
    scaling_time: float = 0.5
    startup_repeat: int = 5
    quick: bool = False
    cold_start: bool = True  # also time first calls with an empty numba cache (~1 min)
    sections: tuple[str, ...] = field(default_factory=lambda: tuple(SECTIONS))

    def figure_link(self, path: Path) -> str:
        """``path`` relative to the report's folder (for markdown links)."""
        return os.path.relpath(path, self.output.parent)


#: ``--quick``: every section on small inputs (for checking the script, not for numbers).
QUICK = dict(
    n=2000,
    reference_n=2000,
    k=2,
    k_ref=1,
    smooth_n=500,
    smooth_numpy_n=200,
    k_smooth=1,
    vtk_n=500,
    mesh_sizes=(2000,),
    io_sizes=(2000,),
    k_mesh=1,
    box_h=0.25,
    optimum_h=(0.34,),
    honeycombs=1,
    scaling_sizes=(1000, 4000),
    scaling_time=0.05,
    startup_repeat=1,
    cold_start=False,
    quick=True,
)


QUICK_CAVEAT = (
    "- **quick run** (`--quick`): inputs far too small for the goals to mean anything; "
    "it checks that the script works"
)


# -- start-up -------------------------------------------------------------------------------


FIRST_CALL = (
    "import numpy as np, hepsmooth as hs; from hepsmooth.elements import regular_pyramid; "
    "hs.smooth(regular_pyramid(6) + np.random.default_rng(0).normal(0, 0.2, (1000, 7, 3)))"
)


def _run_seconds(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def _best_run(cmd: list[str], env: dict[str, str], repeat: int) -> float:
    return min(_run_seconds(cmd, env) for _ in range(max(1, repeat)))


def startup_section(cfg: Config) -> Section:
    """``hepsmooth --help``, the sample job / a first ``smooth`` with a cold and warm cache
    (the cold ones with the shipped kernels and without them), and ``hepsmooth warmup``
    (the install step) from an empty cache."""
    exe = str(Path(sys.executable).with_name("hepsmooth"))
    sample = ROOT / "data" / "honeycomb_distorted.vtu"
    rows, cold_job = [], None
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba-cache")}
        help_t = _best_run([exe, "--help"], env, cfg.startup_repeat)
        rows.append(["`hepsmooth --help`", fmt(help_t, 2), "no numba compilation"])
        job = [exe, "smooth", str(sample), str(Path(tmp) / "out.vtu")]
        first = [sys.executable, "-c", FIRST_CALL]
        if not cfg.cold_start:  # --quick: the default cache, filled by this run's warm-up
            env.pop("NUMBA_CACHE_DIR")
        for label, cmd in (
            ("`hepsmooth smooth` on the sample", job),
            ("python: import + first `hs.smooth` of 1000 elements", first),
        ):
            if cfg.cold_start:
                fresh = str(Path(tmp) / f"compile-{len(rows)}")
                compiling = {**env, "HEPSMOOTH_KERNEL_BUNDLE": "0", "NUMBA_CACHE_DIR": fresh}
                t = _run_seconds(cmd, compiling)
                rows.append([f"{label}, cold numba cache, `HEPSMOOTH_KERNEL_BUNDLE=0`",
                             fmt(t, 2), "compiles its kernels"])  # fmt: skip
                cold = _run_seconds(cmd, env)
                cold_job = cold if cmd is job else cold_job
                rows.append([f"{label}, cold numba cache", fmt(cold, 2),
                             "loads the shipped kernels (kernels.bundle)"])  # fmt: skip
            warm = _best_run(cmd, env, cfg.startup_repeat)
            rows.append([f"{label}, warm numba cache", fmt(warm, 2), "loads them from the cache"])
        if cfg.cold_start:
            env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "warmup-cache")
            t = _run_seconds([exe, "warmup", "--quiet"], env)
            rows.append(["`hepsmooth warmup`, cold numba cache", fmt(t, 2),
                         "the install step: compiles what `mesh.warmup` lists"])  # fmt: skip
    from hepsmooth.kernels import jit

    sec = Section("Start-up")
    sec.lines += [
        "Fresh processes; the cold runs use an empty `NUMBA_CACHE_DIR`, the warm ones the "
        f"cache the cold run left (best of {cfg.startup_repeat}). Kernel target: "
        f"`{jit.TARGET}`; the shipped kernels cover the sample job and the first library "
        'example of the README (docs/decisions.md, "The cold start: shipped kernels").'
        + ("" if cfg.cold_start else " This run skipped the cold runs (`--quick`)."),
        "",
        *table(["command", "wall time [s]", "note"], rows, "lrl"),
    ]
    sec.goals.append(Goal("`hepsmooth --help` wall time [s]", help_t, "<=", 0.5))
    if cold_job is not None:
        why = "the shipped kernels cannot load here (kernels.bundle.bundle_usable)"
        name = "sample job with an empty numba cache [s]"
        sec.goals.append(Goal(name, cold_job, "<=", 6.0, why))
    return sec


# -- report ---------------------------------------------------------------------------------


def machine_lines(cfg: Config) -> list[str]:
    """CPU, kernel target, cores, versions, threading layer of this run."""
    from hepsmooth.kernels import jit

    versions = [f"NumPy {np.__version__}", f"numba {numba.__version__}"]
    versions += [f"{name} {v}" for name, v in peers.versions().items()]
    return [
        f"- CPU: {workloads.cpu_model()}; {os.cpu_count()} logical cores "
        f"({len(os.sched_getaffinity(0))} usable); numba threads {cfg.threads}, threading "
        f"layer `{numba.threading_layer()}`; kernels compiled for `{jit.TARGET}` "
        '(docs/decisions.md, "The cold start: shipped kernels")',
        f"- {element_ratios.library_version()}; Python {sys.version.split()[0]}; "
        + ", ".join(versions),
    ]


def goals_table(goals: list[Goal]) -> list[str]:
    rows = [[g.name, g.op + " " + f"{g.bound:g}", fmt(g.measured, 3), g.verdict] for g in goals]
    return table(["goal", "bound", "measured", "verdict"], rows, "lrrl")


#: What limits the goals that are missed: profiled on the 2-core development machine
#: (2026-12-13, AMD EPYC, numba 0.68.1); these are explanations, not measurements of
#: this run (the tables above are).
LIMITS = """## What limits the missed goals (profiled)

The element kernels and the mesh passes run SIMD across elements (blocks of 64 as
coordinate rows, docs/simd.md); the section "SIMD across elements" shows the packed
instructions LLVM generated for each. What is left:

- **Decomposition GETMe vs `np.copyto`**: 24 scaled face normals per heptahedron, each
  `ν = n / sqrt(sqrt(|n|²))`: 48 square roots and 24 divisions per element. A 256-bit
  `vsqrtpd` issues every ~12 cycles (4 lanes) and `vdivpd` every ~8 on this core, so the
  divider alone needs ≈ 190 cycles per element, about 1.2× the copy on 2 cores before any
  other arithmetic; measured ≈ 2.6×. Taking the roots out (a wrong formula, to see the
  bound) saved a third; an inverse-fourth-root Newton iteration instead of the roots was
  slower. 512-bit vectors do not help a divider-bound loop (same lanes per cycle).
- **`mean_ratio` / `energy` vs VTK's tet shape** (17.6× and 15.3× in the run of
  2026-12-15, from 3.5× and 3.8× with the scalar kernels): three divisions in the cube
  root per tet (`mean_ratio`), five divisions and four roots per tet (`energy`); 20× needs
  ≤ 5 ns per tet per thread against VTK's ≈ 120 ns per tet.
- **float32 vs float64 ≥ 1.7×**: met by the arithmetic-bound kernels (energy 1.8–1.9×,
  the transforms 1.5–1.7×), not by those whose time is the two transpositions and memory
  (`valid` 1.3×, `apex` 1.4–1.5×): half the bytes, but the same number of loads and stores
  per coordinate in the transposition.
- **Cold start** (the sample job with an empty numba cache, goal ≤ 6 s): met by the
  shipped kernels, compiled for x86-64-v3 (docs/decisions.md "The cold start: shipped
  kernels"). Compiling them (`HEPSMOOTH_KERNEL_BUNDLE=0`, or another CPU, Python or numba)
  takes 21–31 s on 2 cores: numba's and LLVM's work per kernel (profiled: about 60 % LLVM
  optimization and machine code, which numba repeats for every compiled function that
  other kernels call; `getme_blocks`, `evaluate_blocks`, the sequential pass and the reset
  on top; parfors a quarter of it). `hepsmooth warmup` compiles for the host at install.
- **float32 mesh iteration vs float64**: 1.3–1.9×, not 2×: the gathers through the int64
  connectivity and the float64 weights and qualities do not shrink with the coordinates.
- **NumPy / transform**: the NumPy references' own time varies by ±20 % between runs, so
  ratios near 25 fall either side of the goal.
- **GETMe time vs the global optimum on the small box**: SciPy's L-BFGS-B with an
  analytic, vectorized gradient converges in ≈ 20 iterations on 1 600 tets (≈ 25 ms);
  GETMe simultaneous needs 14 iterations of ≈ 0.25 ms, where per-iteration overheads
  (kernel launches, the Python loop) weigh on a mesh this small. Tets now run in
  registers in the GETMe and quality passes (2.9× and 3.5× faster than the general cell
  pass, bit-identical), which took this ratio from 1/2.2 to 1/5–1/7. On the 72 000-tet
  box the optimum needs ≈ 100 iterations and GETMe meets the goal (1/16–1/20). Measured as
  well: L-BFGS *stopped when it first reaches GETMe's mean* takes 3–4 iterations, about
  GETMe's own time (0.75–2× in the runs of 2026-12-13) — GETMe's edge is needing no
  gradient, working cell by cell for any cell type, and (combined with its sequential
  phase) the minimum quality, which the mean-maximizing optimum leaves low.
- **A batch streamed from zarr vs the disk's read speed** (measured 2026-12-15 on 10^7
  float32 heptahedra, 0.84 GB): reading the store alone ran at ≈ 1.1 GB/s, copying it to a
  new store with no computation at ≈ 0.45 GB/s (the write and the second stream share the
  disk), and the transform at ≈ 0.28 GB/s with 4 threads on the 2 cores. The output is as
  large as the input, so a transform cannot beat the copy; what it adds is the decomposition
  GETMe itself, ≈ 1 s per 10^7 elements on both cores. The bound is the write plus the
  arithmetic, not Dask: the same chunks run through the in-memory kernel at the same rate.
"""


def report(cfg: Config, sections: list[Section], seconds: float, load: float) -> str:
    goals = [g for s in sections for g in s.goals]
    parts = [
        "# Benchmarks: hepsmooth side by side",
        "",
        "Generated by `python benchmarks/compare.py` "
        f"({' '.join(sys.argv[1:]) or 'default sizes'}) in {seconds / 60:.1f} min. Every "
        "ratio below was measured in this one run, its terms interleaved (the machines are "
        "noisy: compare ratios, not absolute times, between machines).",
        "",
        *machine_lines(cfg),
        *([QUICK_CAVEAT] if cfg.quick else []),
        f"- other processes kept {load:.2f} cores busy on average during the run",
        "",
        "## Goals",
        "",
        *goals_table(goals),
        "",
    ]
    for s in sections:
        parts += s.markdown()
    parts.append(LIMITS)
    return "\n".join(parts)


def box_input(cfg: Config) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The distorted gmsh box ``(h, points, tets)``, or None without gmsh."""
    if not peers.have("gmsh"):
        return None
    points, tets = compare_meshes.distorted_box(cfg.box_h, cfg.distort, cfg.seed)
    return cfg.box_h, points, tets


def run_sections(cfg: Config) -> list[Section]:
    box = box_input(cfg) if {"io", "smoothers"} & set(cfg.sections) else None
    box_mesh = None if box is None else compare_meshes.tet_mesh(box[1], box[2])
    makers = {
        "kernels": lambda: compare_elements.kernels_section(cfg),
        "vtk": lambda: compare_elements.vtk_section(cfg),
        "simd": lambda: compare_elements.simd_section(cfg),
        "iteration": lambda: compare_meshes.iteration_section(cfg),
        "io": lambda: compare_meshes.io_section(cfg, box_mesh),
        "smoothers": lambda: compare_meshes.smoothers_section(cfg, box),
        "external": lambda: external_meshes.external_section(cfg),
        "sliding": lambda: boundary_sliding.sliding_section(cfg),
        "surfaces": lambda: surfaces.surfaces_section(cfg),
        "polyhedra": lambda: polyhedra.polyhedra_section(cfg),
        "untangling": lambda: untangling.untangling_section(cfg),
        "mesquite": lambda: mesquite_smoothing.mesquite_section(cfg),
        "layers": lambda: layers.layers_section(cfg),
        "targets": lambda: targets.targets_section(cfg),
        "dask": lambda: dask_scale.dask_section(cfg),
        "memory": lambda: memory.memory_section(cfg),
        "optimum": lambda: compare_meshes.optimum_section(cfg),
        "scaling": lambda: compare_elements.scaling_section(cfg),
        "startup": lambda: startup_section(cfg),
    }
    out = []
    for name in cfg.sections:
        t0 = time.perf_counter()
        with workloads.numba_threads(cfg.threads):
            out.append(makers[name]())
        print(f"[compare] {name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return out


SECTIONS = (
    "kernels",
    "vtk",
    "simd",
    "iteration",
    "io",
    "smoothers",
    "external",
    "sliding",
    "surfaces",
    "polyhedra",
    "untangling",
    "mesquite",
    "layers",
    "targets",
    "dask",
    "memory",
    "optimum",
    "scaling",
    "startup",
)


def parse_args(argv=None) -> Config:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small inputs (checks the script)")
    p.add_argument("--output", type=Path, help="report path (default docs/benchmarks.md)")
    p.add_argument("--figures", type=Path, help="figure folder (default docs/figures)")
    p.add_argument("--sections", nargs="+", choices=SECTIONS, help="run only these")
    p.add_argument("--threads", type=int, default=2, help="numba threads (default 2)")
    args = p.parse_args(argv)
    cfg = Config(threads=min(args.threads, numba.config.NUMBA_NUM_THREADS))
    if args.quick:
        cfg = replace(cfg, **QUICK)
        element_ratios.MIN_TIME = 0.05
    if args.output:
        cfg = replace(cfg, output=args.output, figures=args.figures or args.output.parent)
    if args.figures:
        cfg = replace(cfg, figures=args.figures)
    if args.sections:
        cfg = replace(cfg, sections=tuple(args.sections))
    return cfg


def main(argv=None) -> int:
    cfg = parse_args(argv)
    meter = element_ratios.LoadMeter()
    t0 = time.perf_counter()
    workloads.warm_up(np.float64)
    sections = run_sections(cfg)
    text = report(cfg, sections, time.perf_counter() - t0, meter.others())
    cfg.output.parent.mkdir(parents=True, exist_ok=True)
    tmp = cfg.output.with_suffix(".md.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(cfg.output)  # never a half-written report
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Peak memory of the big calls, measured as the growth of the process's peak RSS.

Each case runs in a fresh Python process (``python memory.py CASE N``): it builds its input,
warms the kernels up on a small slice (compilation and caches are not counted), takes
``ru_maxrss`` as the baseline, makes the call and reports the growth of ``ru_maxrss``. The
growth is what the call needed on top of its input (the output included), measured by the
OS like ``/usr/bin/time -v`` would, so NumPy, numba's allocator and Python are all in it.

    python benchmarks/memory.py            # the section's markdown (~2 min on 2 cores)
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from sections import Goal, Section, section_main

HERE = Path(__file__).resolve().parent


def _status_mb(key: str) -> float:
    """``VmRSS`` (now) or ``VmHWM`` (peak) of this process from ``/proc/self/status``, MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return float(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _reset_peak() -> None:
    """Start a new peak: writing 5 to ``/proc/self/clear_refs`` resets ``VmHWM`` (Linux)."""
    Path("/proc/self/clear_refs").write_text("5")


def _case(name: str, n: int) -> dict[str, Any]:
    """Run one case in this process; ``{output_mb, growth_mb, seconds}``."""
    import hepsmooth as hs
    from hepsmooth.testing.samples import noisy_pyramids

    if name in ("smooth", "transform_in_place"):
        H = noisy_pyramids(n)
        if name == "smooth":
            hs.smooth(H[:1000], max_iter=3)
            call = lambda: hs.smooth(H, max_iter=3)  # noqa: E731  (the peak comes in iteration 1)
        else:
            warm = H[:1000].copy()
            hs.transform(warm, "face-normal", out=warm)  # the in-place kernel, compiled
            call = lambda: hs.transform(H, "face-normal", out=H)  # noqa: E731
        output = H.nbytes
    else:  # a honeycomb mesh of about n cells: smooth_mesh vs the quality report
        from hepsmooth.mesh.summary import quality_summary

        side = max(2, round((n / 7) ** (1 / 3)))  # 7 cells per prism and layer
        mesh = hs.honeycomb(side, side, side)
        small = hs.honeycomb(2, 2, 2)
        if name == "smooth_mesh":
            hs.smooth_mesh(small, "getme-simultaneous", max_iter=2)
            call = lambda: hs.smooth_mesh(mesh, "getme-simultaneous", max_iter=3)  # noqa: E731
        else:
            quality_summary(small)
            call = lambda: quality_summary(mesh)  # noqa: E731
        output = mesh.points.nbytes
        n = mesh.num_cells
    import gc

    gc.collect()
    _reset_peak()
    base = _status_mb("VmRSS")
    t0 = time.perf_counter()
    call()
    seconds = time.perf_counter() - t0
    growth = _status_mb("VmHWM") - base
    return {"n": n, "output_mb": output / 2**20, "growth_mb": growth, "seconds": seconds}


def measure(name: str, n: int) -> dict[str, Any]:
    """:func:`_case` in a fresh process."""
    out = subprocess.run(
        [sys.executable, str(HERE / "memory.py"), name, str(n)],
        capture_output=True, text=True, check=True, cwd=HERE,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def memory_section(cfg: Any = None) -> Section:
    """The issue's memory goals, sizes smaller with ``cfg.quick``."""
    quick = bool(getattr(cfg, "quick", False))
    sec = Section("Memory: peak RSS growth of the big calls")
    n_el, n_mesh = (20_000, 20_000) if quick else (10_000_000, 1_000_000)
    smooth = measure("smooth", n_el)
    in_place = measure("transform_in_place", n_el)
    mesh_smooth = measure("smooth_mesh", n_mesh)
    mesh_quality = measure("quality", n_mesh)
    sec.lines += [
        "Each call in a fresh process: input built, kernels warmed up on a small slice, then "
        "the growth of the process's peak RSS over the call (`VmHWM`, reset through "
        "`/proc/self/clear_refs` just before, minus `VmRSS` then; what `/usr/bin/time -v` "
        "reports as the peak): NumPy, numba's allocator and Python together. `smooth` runs 3 "
        "iterations (its buffers are all allocated in the first). The quality report is "
        "`hepsmooth quality`'s numbers (`mesh.summary.quality_summary`: cell quality, histograms, "
        "conformity), `smooth_mesh` is GETMe simultaneous, 3 iterations, on the same "
        "honeycomb.",
        "",
        "| call | elements / cells | output [MB] | peak RSS growth [MB] | growth / output "
        "| time [s] |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for label, r in (
        ("`smooth(H)` (heptahedra)", smooth),
        ("`transform(H, out=H)`", in_place),
        ("`smooth_mesh(honeycomb)`", mesh_smooth),
        ("quality report (same honeycomb)", mesh_quality),
    ):
        ratio = r["growth_mb"] / r["output_mb"] if r["output_mb"] else float("nan")
        sec.lines.append(
            f"| {label} | {r['n']:,} | {r['output_mb']:.0f} | {r['growth_mb']:.0f} | "
            f"{ratio:.2f} | {r['seconds']:.2f} |"
        )
    sec.lines += [
        "",
        "`smooth_mesh`'s output is its points array; its growth holds the kernel arrays "
        "(cells by type, node-to-cell lists), quality and the node buffers.",
        "",
    ]
    sec.goals += [
        Goal(f"smooth: peak RSS growth / output ({n_el:,} heptahedra)",
             smooth["growth_mb"] / smooth["output_mb"], "<=", 1.25),
        Goal(f"transform(out=H): peak RSS growth / batch ({n_el:,} heptahedra)",
             in_place["growth_mb"] / in_place["output_mb"], "<=", 0.05),
        Goal(f"quality report / smooth_mesh peak RSS growth ({mesh_quality['n']:,} cells)",
             mesh_quality["growth_mb"] / max(mesh_smooth["growth_mb"], 1e-9), "<=", 1.5),
    ]  # fmt: skip
    return sec


if __name__ == "__main__":
    if len(sys.argv) == 3 and not sys.argv[1].startswith("-"):  # one case, for measure()
        print(json.dumps(_case(sys.argv[1], int(sys.argv[2]))))
    else:
        raise SystemExit(section_main(memory_section, __doc__))

"""Which element kernels numba compiled to SIMD code, how wide, for which instruction set.

    python benchmarks/simd.py [--json] [--throughput N] [--avx2]

Compiles the element kernels afresh (a new numba cache in a temporary folder: numba
shows no assembly for kernels loaded from its cache), runs each on a small batch in
float64 and float32, and counts the packed floating-point arithmetic in the generated
x86-64 assembly (``vaddpd``, ``vdivps``, ``vsqrtpd``, ``vfmadd…``: instructions on
``xmm``/``ymm``/``zmm`` registers that work on 2-16 lanes at once) against the scalar
arithmetic (``…sd``/``…ss``: one lane). ``--throughput N`` also times each kernel
against ``np.copyto`` on N heptahedra, float64 and float32, interleaved. ``--avx2``
compiles for an AVX2-only target instead of this CPU (``NUMBA_CPU_NAME=haswell`` and
this CPU's features without AVX-512, :func:`avx2_env`), which is how a CPU without
AVX-512 runs the same code.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ARITH = r"(?:add|sub|mul|div|sqrt|min|max|f[n]?m(?:add|sub)\d{3})"
PACKED = re.compile(rf"\tv{ARITH}p([sd])\t[^\n]*%([xyz])mm")
SCALAR = re.compile(rf"\tv{ARITH}s([sd])\t")
WIDTH = {"x": 128, "y": 256, "z": 512}
TRANSFORMS = (
    "decomposition",
    "face-normal",
    "apex",
    "centroid",
    "apex-centroid",
    "apex-centroid-fixed-base",
)


def isa() -> dict[str, str]:
    """The target numba compiles for: CPU name and whether AVX2 / AVX-512 are enabled."""
    import llvmlite.binding as llvm
    from numba.core import config

    name = config.CPU_NAME or llvm.get_host_cpu_name()
    features = config.CPU_FEATURES
    if features is None:
        features = llvm.get_host_cpu_features().flatten()
    enabled = {f[1:] for f in features.split(",") if f.startswith("+")}
    if not features:  # the CPU name's own features (hepsmooth's portable x86-64-v3)
        enabled = {"x86-64-v4": {"avx512f", "avx2"}, "x86-64-v3": {"avx2"}}.get(name, set())
    widest = "AVX-512" if "avx512f" in enabled else "AVX2" if "avx2" in enabled else "SSE"
    return {"cpu": name, "vector ISA": widest, "forced": str(bool(config.CPU_NAME))}


def count(asm: str) -> dict[str, int]:
    """Packed arithmetic by register width, and scalar arithmetic, in one kernel's assembly."""
    out = {"scalar": len(SCALAR.findall(asm))}
    for _, reg in PACKED.findall(asm):
        key = f"packed{WIDTH[reg]}"
        out[key] = out.get(key, 0) + 1
    return out


def _kernels():
    """``name -> (dispatcher, call)`` of every element kernel (``call(dtype)`` runs it)."""
    import hepsmooth as hs
    from hepsmooth.elements.smoothing import step_kernel
    from hepsmooth.elements.transforms import transform_kernel
    from hepsmooth.kernels import quality as kq
    from hepsmooth.kernels.mesh import cell as kc
    from hepsmooth.mesh.generate import honeycomb
    from hepsmooth.testing.samples import noisy_pyramids

    def batch(dtype):
        return noisy_pyramids(300, seed=3).astype(dtype)

    kernels = {
        "mean_ratio": (kq.REDUCERS["MEAN_RATIO"], lambda t: hs.mean_ratio(batch(t))),
        "energy": (kq.REDUCERS["ENERGY"], lambda t: hs.energy(batch(t))),
        "valid": (kq.REDUCERS["MIN_VOLUME6"], lambda t: hs.valid(batch(t))),
        "volume": (kq.REDUCERS["VOLUME"], lambda t: hs.volume(batch(t))),
        "regularity": (kq.regularity, lambda t: hs.regularity(batch(t))),
    }
    for m in TRANSFORMS:
        kernels[f"transform {m}"] = (
            transform_kernel(m),
            lambda t, m=m: hs.transform(batch(t), m),
        )
    kernels["smooth step (decomposition)"] = (
        step_kernel("decomposition"),
        lambda t: hs.smooth(batch(t), max_iter=2),
    )
    # The mesh block passes (one compilation serves every table type; a float32 mesh runs
    # them in float32).
    mesh = honeycomb(4, 4, 2, distort=0.3)

    def run(t):
        mesh_t = mesh.with_points(mesh.points.astype(t))
        hs.smooth_mesh(mesh_t, method="getme-simultaneous", max_iter=2)

    kernels["mesh quality pass"] = (kc.evaluate_blocks, run)
    kernels["mesh GETMe pass"] = (kc.getme_blocks, run)
    return kernels


def avx2_env() -> dict[str, str]:
    """Environment for an AVX2-only numba target: Haswell, this CPU's features minus
    AVX-512 and AMX."""
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features().flatten().split(",")
    off = [("-" + f[1:]) if f[1:].startswith(("avx512", "amx")) else f for f in features]
    return {"NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": ",".join(off)}


def throughput(n: int, threads: int = 2) -> dict[str, dict[str, float]]:
    """``kernel -> {"float64": t / copyto, "float32": t / copyto, "f64 / f32": time ratio}``
    on ``n`` distorted heptahedra (best of interleaved repetitions)."""
    import numpy as np
    import workloads
    from element_ratios import best_of

    import hepsmooth as hs

    calls = {
        "mean_ratio": lambda X, o: hs.mean_ratio(X),
        "energy": lambda X, o: hs.energy(X),
        "valid": lambda X, o: hs.valid(X),
        **{f"transform {m}": (lambda X, o, m=m: hs.transform(X, m, out=o)) for m in TRANSFORMS},
    }
    res: dict[str, dict[str, float]] = {}
    with workloads.numba_threads(threads):
        data = {}
        for dt in (np.float64, np.float32):
            X = workloads.distorted_heptahedra(n, dt)
            data[np.dtype(dt).name] = (X, workloads.preallocated_like(X))
        for name, f in calls.items():
            funcs = {}
            for dt, (X, o) in data.items():
                funcs[dt] = (lambda f=f, X=X, o=o: f(X, o), 10)
                funcs["copy " + dt] = (lambda X=X, o=o: np.copyto(o, X), 10)
            for fn, _ in funcs.values():
                fn()  # compile outside the timing
            t = best_of(funcs)
            res[name] = {dt: t[dt] / t["copy " + dt] for dt in data}
            res[name]["f64 / f32"] = t["float64"] / t["float32"]
    return res


def measure(dtypes=("float64", "float32"), n: int = 0) -> dict:
    """Compile and count in this process (its numba cache must be empty: see ``main``);
    with ``n``, also :func:`throughput` on ``n`` elements."""
    import numpy as np

    rows = []
    for name, (dispatcher, call) in _kernels().items():
        for dt in dtypes:
            call(np.dtype(dt).type)
            sig = next(s for s in dispatcher.signatures if str(s[0].dtype) == dt)
            asm = dispatcher.inspect_asm(sig)
            rows.append({"kernel": name, "dtype": dt, **count(asm)})
    out = {"isa": isa(), "kernels": rows}
    if n:
        out["throughput"] = throughput(n)
    return out


def fresh_measure(env: dict | None = None, n: int = 0) -> dict:
    """``measure`` in a subprocess with an empty numba cache (and ``env`` added); the same
    call again in this process returns the first result (each costs a full compilation)."""
    return json.loads(_fresh_measure(tuple(sorted((env or {}).items())), n))


@functools.cache
def _fresh_measure(env: tuple[tuple[str, str], ...], n: int) -> str:
    with tempfile.TemporaryDirectory() as cache:
        # This CPU's own target unless env names one: not hepsmooth's default x86-64-v3,
        # nor the NUMBA_CPU_NAME that this process's kernels (x86-64-v3) set for children.
        full = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CPU_")}
        full.update(NUMBA_CACHE_DIR=cache, HEPSMOOTH_KERNEL_BUNDLE="0",
                    HEPSMOOTH_KERNEL_TARGET="host", **dict(env))  # fmt: skip
        script = Path(__file__).resolve()
        res = subprocess.run(
            [sys.executable, str(script), "--json", "--here", "--throughput", str(n)],
            env=full,
            capture_output=True,
            text=True,
            check=True,
        )
    return res.stdout


def markdown(result: dict) -> str:
    """The table of ``measure``'s result."""
    i = result["isa"]
    lines = [
        f"Target: `{i['cpu']}` ({i['vector ISA']}{', forced' if i['forced'] == 'True' else ''})",
        "",
        "| kernel | dtype | packed 128 | packed 256 | packed 512 | scalar |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for r in result["kernels"]:
        cells = [r["kernel"], r["dtype"], *(r.get(f"packed{w}", 0) for w in (128, 256, 512))]
        lines.append("| " + " | ".join(map(str, [*cells, r["scalar"]])) + " |")
    if "throughput" in result:
        lines += ["", "| kernel | float64 / np.copyto | float32 / np.copyto | f64 / f32 |"]
        lines.append("| --- | ---: | ---: | ---: |")
        for name, r in result["throughput"].items():
            lines.append(
                f"| {name} | {r['float64']:.2f} | {r['float32']:.2f} | {r['f64 / f32']:.2f} |"
            )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--here", action="store_true", help="measure in this process (empty cache)")
    ap.add_argument("--throughput", type=int, default=0, metavar="N", help="also time on N")
    ap.add_argument("--avx2", action="store_true", help="compile for an AVX2-only target")
    args = ap.parse_args()
    if args.here:
        result = measure(n=args.throughput)
    else:
        result = fresh_measure(avx2_env() if args.avx2 else None, args.throughput)
    print(json.dumps(result) if args.json else markdown(result))


if __name__ == "__main__":
    main()

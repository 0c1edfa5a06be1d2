"""Element kernel times against their baselines, measured in one run.

    python benchmarks/element_ratios.py [--n 1000000] [--threads 2] [--dtype float64]
                                        [--output docs/element_benchmarks.md] [--profile]
                                        [--wait-idle SECONDS]

Each kernel is timed together with its baselines (``np.copyto`` into a
preallocated array of the same shape, ``np.copy``, the NumPy reference of
``hepsmooth.testing.reference``), repetitions interleaved (kernel, baseline, kernel,
...), best of k. Ratios of times taken in the same run are robust to a machine
that is busy with other work; absolute times are not. Prints a markdown report
(machine, table, issue targets met / not met) and optionally writes it to a file.
``--profile`` adds the diagnostics used to explain missed targets (dtype, threads,
input validation, output allocation).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import workloads
from workloads import METHODS, REFERENCE_QUALITY, cpu_model, numba_threads, power_of_ten

import hepsmooth as hs
from hepsmooth.elements import quality as _quality
from hepsmooth.elements import transforms as _transforms
from hepsmooth.elements import validation as _validate

#: Issue targets on 10^6 float64 heptahedra with 2 threads: (row, ratio column, bound).
TARGET_CONFIG = {"n": 10**6, "dtype": "float64", "threads": 2}
TARGETS = (
    ("transform getme (out)", "kernel / baseline", "<=", 2.0),
    ("transform getme (alloc)", "numpy / kernel", ">=", 25.0),
    ("energy", "numpy / kernel", ">=", 30.0),
    ("mean_ratio", "numpy / kernel", ">=", 30.0),
    ("transform decomposition (out)", "kernel / baseline", "<=", 4.0),
    ("smooth", "numpy / kernel", ">=", 20.0),
)


@dataclass
class Row:
    """One table row: a kernel, its floor baseline and its NumPy reference (seconds)."""

    kernel: str
    t_kernel: float
    baseline: str
    t_baseline: float
    t_numpy: float | None = None
    note: str = ""

    def ratio(self, column: str) -> float | None:
        """``"kernel / baseline"`` or ``"numpy / kernel"``."""
        if column == "kernel / baseline":
            return self.t_kernel / self.t_baseline
        return None if self.t_numpy is None else self.t_numpy / self.t_kernel


# -- timing -------------------------------------------------------------------------------


#: Seconds each group of fast functions keeps repeating (more chances to hit a quiet moment).
MIN_TIME = 3.0


def best_of(
    funcs: dict[str, tuple[Callable[[], object], int]], min_time: float | None = None
) -> dict[str, float]:
    """Best wall time of each ``name: (function, repetitions)``, repetitions interleaved.

    Round ``r`` calls every function that still has repetitions left, in order,
    so that slow drifts of the machine's load hit kernel and baseline alike.
    The functions with the most repetitions then go on (interleaved) until they
    have run ``min_time`` (default ``MIN_TIME``) s in all: best-of-k on a busy machine needs
    enough tries to catch moments when no other process holds a core.
    """
    min_time = MIN_TIME if min_time is None else min_time  # read late: compare.py --quick
    best = dict.fromkeys(funcs, float("inf"))
    k_max = max(k for _, k in funcs.values())
    spent = 0.0  # run time of the functions with k_max repetitions
    r = 0
    while r < k_max or (r < 100 * k_max and spent < min_time):
        for name, (fn, k) in funcs.items():
            if r < k or (r >= k_max and k == k_max):
                t0 = time.perf_counter()
                fn()
                dt = time.perf_counter() - t0
                best[name] = min(best[name], dt)
                spent += dt if k == k_max else 0.0
        r += 1
    return best


def best_wall_and_cpu(fn: Callable[[], object], k: int) -> tuple[float, float]:
    """Best wall time and the process CPU time of that same repetition."""
    best = (float("inf"), 0.0)
    for _ in range(k):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        best = min(best, (time.perf_counter() - w0, time.process_time() - c0))
    return best


# -- measurements -------------------------------------------------------------------------


@dataclass
class Setup:
    """Inputs shared by the measurements."""

    X: np.ndarray
    out: np.ndarray
    X_ref: np.ndarray  # the first ``ref_n`` elements, for the NumPy reference
    k: int
    k_ref: int

    @property
    def ref_scale(self) -> float:
        """Factor from NumPy time on ``X_ref`` to (per-element scaled) time on ``X``."""
        return self.X.shape[0] / self.X_ref.shape[0]

    @property
    def ref_note(self) -> str:
        if self.X_ref.shape[0] == self.X.shape[0]:
            return ""
        return f"NumPy on N={power_of_ten(self.X_ref.shape[0])}, scaled per element"


def measure_transform(s: Setup, method: str) -> list[Row]:
    """Rows ``transform <method> (out)`` vs ``np.copyto`` and ``(alloc)`` vs ``np.copy``."""
    reference = workloads.reference_transform(method)
    t = best_of(
        {
            "out": (lambda: hs.transform(s.X, method, sigma=0.1, out=s.out), s.k),
            "copyto": (lambda: np.copyto(s.out, s.X), s.k),
            "alloc": (lambda: hs.transform(s.X, method, sigma=0.1), s.k),
            "copy": (lambda: np.copy(s.X), s.k),
            "numpy": (lambda: reference(s.X_ref), s.k_ref),
        }
    )
    t_numpy = t["numpy"] * s.ref_scale
    return [
        Row(f"transform {method} (out)", t["out"], "np.copyto", t["copyto"], t_numpy, s.ref_note),
        Row(f"transform {method} (alloc)", t["alloc"], "np.copy", t["copy"], t_numpy, s.ref_note),
    ]


def measure_quality(s: Setup, name: str) -> Row:
    """Row of a quality measure (``energy``, ``mean_ratio``, ``regularity``) vs ``np.copyto``."""
    kernel, reference = getattr(hs, name), REFERENCE_QUALITY[name]
    t = best_of(
        {
            "kernel": (lambda: kernel(s.X), s.k),
            "copyto": (lambda: np.copyto(s.out, s.X), s.k),
            "numpy": (lambda: reference(s.X_ref), s.k_ref),
        }
    )
    return Row(name, t["kernel"], "np.copyto", t["copyto"], t["numpy"] * s.ref_scale, s.ref_note)


def _iteration_summary(iterations: np.ndarray) -> str:
    return (
        f"median {int(np.median(iterations))}, max {int(iterations.max())}, "
        f"{iterations.sum() / iterations.size:.1f} element-iterations per element"
    )


def measure_smooth(n: int, numpy_n: int, dtype, k: int, k_numpy: int) -> tuple[Row, list[str]]:
    """``smooth`` of ``n`` distorted heptahedra vs the NumPy loop (on the first ``numpy_n``).

    When ``numpy_n < n`` the ratio is taken against the kernel on the same
    ``numpy_n`` elements (like for like); the row's kernel time is the full run.
    """
    X = workloads.distorted_heptahedra(n, dtype)
    sub = X[:numpy_n]
    buf = np.empty_like(X)
    numpy_iterations = []

    def numpy_loop():
        numpy_iterations[:] = [workloads.numpy_smooth(sub)[1]]

    t = best_of(
        {
            "kernel": (lambda: hs.smooth(X), k),
            "copyto": (lambda: np.copyto(buf, X), k),
            "kernel_sub": (lambda: hs.smooth(sub), k_numpy if numpy_n < n else 0),
            "numpy": (numpy_loop, k_numpy),
        }
    )
    kernel_sub = t["kernel_sub"] if numpy_n < n else t["kernel"]
    notes = [f"`hs.smooth` on N={power_of_ten(n)}: {_smooth_iterations(X)}"]
    note = ""
    if numpy_n < n:
        note = f"NumPy loop on N={power_of_ten(numpy_n)}, scaled by the kernel's ratio there"
        notes.append(
            f"NumPy loop too slow for N={power_of_ten(n)}: both run on the first "
            f"{power_of_ten(numpy_n)} elements, kernel {kernel_sub:.3f} s, "
            f"NumPy {t['numpy']:.3f} s"
        )
    notes.append(
        f"NumPy loop on N={power_of_ten(numpy_n)}: iterations "
        f"{_iteration_summary(numpy_iterations[0])}"
    )
    t_numpy = t["numpy"] * t["kernel"] / kernel_sub
    return Row("smooth", t["kernel"], "np.copyto", t["copyto"], t_numpy, note), notes


def _smooth_iterations(X: np.ndarray) -> str:
    """Iteration statistics of ``hs.smooth(X)`` (a separate, untimed run)."""
    _, info = hs.smooth(X, return_info=True)
    return f"{info.summary()}; iterations {_iteration_summary(info.iterations)}"


# -- profiling ----------------------------------------------------------------------------


def profile_dtypes_threads(n: int, k: int, threads: int) -> list[str]:
    """Kernel / copyto for float32 and float64, 1 and ``threads`` threads (wall and CPU)."""
    lines = ["| kernel | dtype | threads | kernel [ms] | CPU [ms] | np.copyto [ms] | ratio |"]
    lines.append("|---|---|---:|---:|---:|---:|---:|")
    kernels = {
        "transform face-normal (out)": lambda X, o: hs.transform(X, "face-normal", out=o),
        "transform decomposition (out)": lambda X, o: hs.transform(
            X, "decomposition", sigma=0.1, out=o
        ),
        "energy": lambda X, o: hs.energy(X),
        "mean_ratio": lambda X, o: hs.mean_ratio(X),
    }
    for dtype in (np.float32, np.float64):
        X = workloads.distorted_heptahedra(n, dtype)
        out = workloads.preallocated_like(X)
        for th in sorted({1, threads}):
            with numba_threads(th):
                for name, fn in kernels.items():
                    wall, cpu = best_wall_and_cpu(lambda fn=fn, X=X, o=out: fn(X, o), k)
                    floor = best_of({"c": (lambda X=X, o=out: np.copyto(o, X), k)})["c"]
                    lines.append(
                        f"| {name} | {X.dtype.name} | {th} | {wall * 1e3:.1f} | {cpu * 1e3:.1f} "
                        f"| {floor * 1e3:.1f} | {wall / floor:.1f} |"
                    )
    return lines


def raw_transform() -> Callable:
    """``f(X, method, out)``: the kernel call below ``hs.transform`` (validated input)."""
    return lambda X, m, out: _transforms.apply_transform(X, m, 0.1, "consistent", "sqrt", out)


def raw_reduce() -> Callable:
    """``f(X, measure)``: the kernel call below ``hs.energy`` / ``hs.mean_ratio``."""
    return lambda X, measure: _quality.reduce_measure(X, 0, np.zeros((0, 3), X.dtype), measure)


def profile_overheads(s: Setup) -> list[str]:
    """Cost of the API layer: validation (``np.isfinite``), allocation, raw kernel calls."""
    X, out, k = s.X, s.out, s.k
    funcs = {}
    raw, reduce = raw_transform(), raw_reduce()
    for m in ("face-normal", "decomposition"):
        funcs[f"hs.transform {m} (out)"] = (lambda m=m: hs.transform(X, m, sigma=0.1, out=out), k)
        funcs[f"hs.transform {m} (out), kernel call only"] = (lambda m=m: raw(X, m, out), k)
    for name, measure in (("energy", "ENERGY"), ("mean_ratio", "MEAN_RATIO")):
        funcs[f"hs.{name}"] = (lambda name=name: getattr(hs, name)(X), k)
        funcs[f"hs.{name}, kernel call only"] = (lambda m=measure: reduce(X, m), k)
    funcs["validation: validation.as_elements(X)"] = (lambda: _validate.as_elements(X), k)
    funcs["validation: of which np.isfinite(X).all()"] = (lambda: np.isfinite(X).all(), k)
    funcs["np.empty_like(X) + first touch"] = (lambda: np.empty_like(X).fill(0.0), k)
    funcs["np.copyto"] = (lambda: np.copyto(out, X), k)
    t = best_of(funcs)
    lines = ["| operation | time [ms] | / np.copyto |", "|---|---:|---:|"]
    lines += [f"| {k} | {v * 1e3:.2f} | {v / t['np.copyto']:.2f} |" for k, v in t.items()]
    return lines


# -- machine load -------------------------------------------------------------------------


class LoadMeter:
    """CPU time that *other* processes used while we ran (/proc/stat minus our own)."""

    def __init__(self) -> None:
        self.start = self._sample()

    @staticmethod
    def _sample() -> tuple[float, float, float]:
        """``(wall, busy CPU seconds of the machine, CPU seconds of this process)``."""
        try:
            fields = [int(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
            busy = (sum(fields) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")
        except (OSError, ValueError, IndexError):
            busy = float("nan")
        return time.perf_counter(), busy, time.process_time()

    def others(self) -> float:
        """Average number of cores busy with other processes since the start."""
        wall, busy, own = (b - a for a, b in zip(self.start, self._sample(), strict=True))
        return max(busy - own, 0.0) / wall if wall > 0 else float("nan")


def wait_until_idle(timeout: float, threshold: float = 0.25) -> float:
    """Wait (1 s windows, at most ``timeout`` s) until other processes use < ``threshold`` cores.

    Returns the last measured load of other processes.
    """
    deadline = time.perf_counter() + timeout
    while True:
        meter = LoadMeter()
        time.sleep(1.0)
        load = meter.others()
        if load < threshold or time.perf_counter() >= deadline:
            return load


# -- report -------------------------------------------------------------------------------


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def library_version() -> str:
    """``hepsmooth <version>, git <commit>`` (``+ local changes`` if hepsmooth/ is modified)."""
    root = Path(__file__).resolve().parent.parent

    def git(*cmd: str) -> str:
        return subprocess.run(
            ["git", *cmd], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()

    try:
        commit = git("rev-parse", "--short", "HEAD")
        dirty = " + local changes" if git("status", "--porcelain", "--", "hepsmooth") else ""
    except (OSError, subprocess.CalledProcessError):
        return f"hepsmooth {hs.__version__}"
    return f"hepsmooth {hs.__version__}, git {commit}{dirty}"


def machine_info(threads: int, load_start: str, others: float) -> list[str]:
    """Markdown bullet lines describing the machine and software."""
    return [
        f"- CPU: {cpu_model()}; {os.cpu_count()} logical cores "
        f"({len(os.sched_getaffinity(0))} usable)",
        f"- {library_version()}; Python {platform.python_version()}, NumPy {np.__version__}, "
        f"numba {numba.__version__}",
        f"- numba threads {threads} (of {numba.config.NUMBA_NUM_THREADS}), "
        f"threading layer `{numba.threading_layer()}`",
        f"- load average (1, 5, 15 min) at the start: {load_start}; at the end: {_load()} "
        "(other work on the machine: ratios, measured interleaved, are the robust numbers)",
        f"- other processes kept on average {others:.2f} of the {os.cpu_count()} cores busy "
        "during the measurements",
        *_contention_warning(threads, others),
    ]


def _contention_warning(threads: int, others: float) -> list[str]:
    """A caveat when other processes held cores the kernels' threads needed."""
    if others < 0.25 or threads < 2:
        return []
    return [
        f"- **caveat**: with {others:.2f} cores taken by other work, {threads}-thread wall "
        "times can be no better than 1-thread ones (each parallel region waits for its "
        "slowest thread); the CPU column of *dtype and threads* (`--profile`) gives the "
        "per-element cost independent of the load"
    ]


def _fmt(x: float | None, digits: int = 1) -> str:
    return "—" if x is None else f"{x:.{digits}f}"


def table(rows: list[Row]) -> list[str]:
    """The markdown table of times (ms) and ratios."""
    lines = [
        "| kernel | kernel [ms] | baseline | baseline [ms] | kernel / baseline "
        "| NumPy [ms] | NumPy / kernel | note |",
        "|---|---:|---|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        t_numpy = None if r.t_numpy is None else r.t_numpy * 1e3
        lines.append(
            f"| {r.kernel} | {r.t_kernel * 1e3:.2f} | {r.baseline} | {r.t_baseline * 1e3:.2f} "
            f"| {r.ratio('kernel / baseline'):.2f} | {_fmt(t_numpy)} "
            f"| {_fmt(r.ratio('numpy / kernel'))} | {r.note} |"
        )
    return lines


def targets(rows: list[Row], config: dict) -> list[str]:
    """Target lines, met / not met."""
    by_name = {r.kernel: r for r in rows}
    lines = []
    if config != TARGET_CONFIG:
        lines.append(f"Targets are set for {TARGET_CONFIG}; this run used {config}.\n")
    lines += ["| target | measured | met |", "|---|---:|---|"]
    for name, column, op, bound in TARGETS:
        value = by_name[name].ratio(column) if name in by_name else None
        met = None if value is None else (value <= bound if op == "<=" else value >= bound)
        label = {None: "not measured", True: "met", False: "**not met**"}[met]
        lines.append(f"| {name}: {column} {op} {bound:g} | {_fmt(value)} | {label} |")
    return lines


def report(args, rows: list[Row], notes: list[str], extra: list[str], load: tuple) -> str:
    config = {"n": args.n, "dtype": args.dtype, "threads": args.threads}
    parts = [
        "# Element kernel benchmarks",
        "",
        f"`python benchmarks/{Path(__file__).name} {' '.join(sys.argv[1:])}`".replace(" `", "`"),
        "",
        f"{power_of_ten(args.n)} distorted heptahedra (regular hexagonal pyramid + Gaussian "
        f"node noise {workloads.NOISE}), {args.dtype}, {args.threads} numba threads. Best of "
        f"{args.k} (NumPy: {args.k_ref}) interleaved repetitions; times in ms.",
        "",
        *machine_info(args.threads, *load),
        "",
        *table(rows),
        "",
        *[f"- {n}" for n in notes],
        "",
        "## Targets",
        "",
        *targets(rows, config),
    ]
    return "\n".join([*parts, *extra, ""])


# -- main ---------------------------------------------------------------------------------


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--n", type=int, default=10**6, help="elements (default 10^6)")
    p.add_argument("--threads", type=int, default=2, help="numba threads (default 2)")
    p.add_argument("--dtype", choices=("float32", "float64"), default="float64")
    p.add_argument("--k", type=int, default=10, help="repetitions of kernels and baselines")
    p.add_argument("--k-ref", type=int, default=3, help="repetitions of NumPy references")
    p.add_argument("--ref-n", type=int, default=None, help="elements for NumPy (default --n)")
    p.add_argument("--smooth-n", type=int, default=10**5, help="elements for smooth")
    p.add_argument(
        "--smooth-numpy-n", type=int, default=10**4, help="elements for the NumPy smooth loop"
    )
    p.add_argument("--k-smooth", type=int, default=3, help="repetitions of smooth")
    p.add_argument(
        "--k-smooth-numpy", type=int, default=1, help="repetitions of the NumPy smooth loop"
    )
    p.add_argument("--output", type=Path, default=None, help="also write the report here")
    p.add_argument("--profile", action="store_true", help="add the diagnostics sections")
    p.add_argument(
        "--wait-idle",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="first wait (at most this long) until other processes leave the cores idle",
    )
    return p.parse_args(argv)


def measure_all(args: argparse.Namespace, s: Setup, dtype) -> tuple[list[Row], list[str]]:
    """The main table: transforms, quality measures and smoothing."""
    rows = [row for m in METHODS for row in measure_transform(s, m)]
    rows += [measure_quality(s, name) for name in REFERENCE_QUALITY]
    smooth_n = min(args.smooth_numpy_n, args.smooth_n)
    smooth_row, notes = measure_smooth(
        args.smooth_n, smooth_n, dtype, args.k_smooth, args.k_smooth_numpy
    )
    return [*rows, smooth_row], notes


def run(args: argparse.Namespace) -> str:
    """All measurements; returns the markdown report."""
    if args.wait_idle > 0:
        wait_until_idle(args.wait_idle)
    load_start, meter = _load(), LoadMeter()
    dtype = np.dtype(args.dtype).type
    workloads.warm_up(dtype)
    X = workloads.distorted_heptahedra(args.n, dtype)
    ref_n = min(args.ref_n or args.n, args.n)
    s = Setup(X, workloads.preallocated_like(X), X[:ref_n], args.k, args.k_ref)
    with numba_threads(args.threads):
        rows, notes = measure_all(args, s, dtype)
    others = meter.others()
    extra = []
    if args.profile:
        with numba_threads(args.threads):
            extra += ["", "## API overheads", "", *profile_overheads(s)]
        extra += ["", "## dtype and threads", ""]
        extra += profile_dtypes_threads(args.n, args.k, args.threads)
    return report(args, rows, notes, extra, (load_start, others))


def main(argv=None) -> None:
    args = parse_args(argv)
    text = run(args)
    print(text)
    if args.output is not None:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text)


if __name__ == "__main__":
    main()

"""Element-level untangling (docs/spec.md §3.1): random node sets, ``untangle`` auto vs off.

For each family and base size, ``N`` elements with standard-normal node coordinates (most
are tangled: inverted, or their base winds around the axis other than once) are smoothed
with the default decomposition GETMe, once with ``untangle="off"`` and once with
``"auto"``; the table gives the share that ends regular, the median iterations of those,
the restarts, and the wall time of each call. A last row times both modes on noisy
*valid* heptahedra (nothing to untangle: the cost of the tangle check alone).

    python benchmarks/element_untangling.py [--n 2000] [--quick] [--output FILE]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import sections

import hepsmooth as hs

#: (family, base nodes n, max_iter): heptagons need up to ~1000 steps.
CASES = (("pyramid", 3, 300), ("pyramid", 4, 300), ("pyramid", 5, 300), ("pyramid", 6, 300),
         ("pyramid", 7, 1000), ("pyramid", 8, 300), ("bipyramid", 4, 300),
         ("bipyramid", 6, 300))  # fmt: skip


def _run(H: np.ndarray, cell: str, max_iter: int, untangle: str) -> tuple[object, float]:
    t0 = time.perf_counter()
    _, info = hs.smooth(H, return_info=True, family=cell, max_iter=max_iter, untangle=untangle)
    return info, time.perf_counter() - t0


def _cells(info, seconds: float) -> list[str]:
    done = info.converged
    its = f"{int(np.median(info.iterations[done]))}" if done.any() else "—"
    return [f"{100 * done.mean():.1f} %", its, f"{seconds:.2f}"]


def rows(n: int, seed: int = 0) -> list[list[str]]:
    """The table's rows (see the module docstring)."""
    out = []
    for cell, base, max_iter in CASES:
        rng = np.random.default_rng(seed + base + 10 * (cell == "bipyramid"))
        H = rng.normal(size=(n, base + (1 if cell == "pyramid" else 2), 3))
        off, t_off = _run(H, cell, max_iter, "off")
        auto, t_auto = _run(H, cell, max_iter, "auto")
        out.append([f"{cell} n = {base}", f"{100 * auto.tangled_input.mean():.1f} %",
                    *_cells(off, t_off), *_cells(auto, t_auto),
                    f"{int(auto.restarted.sum())}"])  # fmt: skip
    rng = np.random.default_rng(seed)
    H = hs.elements.regular_pyramid(6) + 0.05 * rng.normal(size=(25 * n, 7, 3))
    off, t_off = _run(H, "pyramid", 1000, "off")
    auto, t_auto = _run(H, "pyramid", 1000, "auto")
    tangled = f"{100 * auto.tangled_input.mean():.1f} %"
    out.append([f"noisy valid heptahedra ({25 * n})", tangled, *_cells(off, t_off),
                *_cells(auto, t_auto), f"{int(auto.restarted.sum())}"])  # fmt: skip
    return out


HEADER = ("elements", "tangled input", "regular (off)", "median it. (off)", "s (off)",
          "regular (auto)", "median it. (auto)", "s (auto)", "restarted")  # fmt: skip


def table(n: int) -> str:
    return "\n".join(sections.table(HEADER, rows(n))) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=2000, help="random elements per case")
    p.add_argument("--quick", action="store_true", help="20 elements per case (a smoke run)")
    p.add_argument("--output", help="write the table here (default: stdout)")
    args = p.parse_args(argv)
    sections.emit(table(20 if args.quick else args.n), args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

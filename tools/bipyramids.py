"""Bipyramid study: does decomposition GETMe regularize n-gonal bipyramids, and to what shape?

Run from the repository root::

    python -m tools.bipyramids [--n 2000] [--out docs/bipyramids.md]

For pyramids and bipyramids with n = 3..8 base nodes, on two seeded sets per n (regular
elements with Gaussian node noise 0.2 × circumradius; random valid star-shaped elements),
it runs ``hepsmooth.smooth(method="decomposition")`` with the default σ and tolerance and
measures the share that becomes regular, the iterations, the limit shape (apex height over
base circumradius, top and bottom apex separately; lateral over base edge; mean ratio), what
the others end as, and the energy range of every input and output (the paper's Theorem 2.1
bound 0 < f < 1). The fixed point is computed precisely from exactly regular starts with
unequal apex heights. Writes ``docs/bipyramids.md``: the design decisions of
``family="bipyramid"`` and the measured findings. Deterministic apart from one marked
run-time line; about a minute with the default N.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numba
import numpy as np

import hepsmooth as hs
from hepsmooth.elements import regular_bipyramid, regular_pyramid
from hepsmooth.elements.families import family_tables
from hepsmooth.methods import DECOMPOSITION_SIGMA
from hepsmooth.testing.samples import random_valid

from .tables import compact, markdown_table, percent

COMMAND = "python -m tools.bipyramids"
DEFAULT_OUT = Path(__file__).resolve().parents[1] / "docs" / "bipyramids.md"
CELLS = ("pyramid", "bipyramid")
NS = (3, 4, 5, 6, 7, 8)
N_DEFAULT = 2000
NOISE = 0.2  # node noise standard deviation, × circumradius
SEEDS = {"noise": 21, "random valid": 22}
MAX_ITER = 1000  # smooth's default
TOL = 1e-6  # smooth's default
#: Fixed point: exactly regular bases, apex heights (top, bottom) × circumradius, no tolerance.
FIXED_START = (0.5, 2.0)
FIXED_STEPS = 3000  # n = 8 needs them to leave the unstable regular shape
#: Reference limits: the regular octahedron (n = 4, height = circumradius) and the
#: hexagonal pyramid's decomposition GETMe limit (docs/regularization.md).
OCTAHEDRON = 1.0
HEPTAHEDRON_LIMIT = 1.049115
SAME = 1e-5  # two medians of h/R "agree" when this close (elements stop at tol 1e-6)


def regular(cell: str, n: int, top: float = 1.0, bottom: float = 1.0) -> np.ndarray:
    """The regular element of circumradius 1, apexes at heights ``top`` / ``-bottom``."""
    if cell == "pyramid":
        return regular_pyramid(n, 1.0, top)
    X = regular_bipyramid(n, 1.0, top)
    X[n + 1, 2] = -bottom
    return X


def noise_set(cell: str, n: int, size: int) -> np.ndarray:
    rng = np.random.default_rng([SEEDS["noise"], n, CELLS.index(cell)])
    return regular(cell, n) + NOISE * rng.standard_normal((size, *regular(cell, n).shape))


def valid_set(cell: str, n: int, size: int) -> np.ndarray:
    return random_valid(
        size, n=n, family=cell, seed=1000 * SEEDS["random valid"] + 10 * n + len(cell)
    )


def shape(X: np.ndarray, cell: str) -> dict[str, np.ndarray]:
    """Limit-shape descriptors per element.

    ``top`` / ``bottom``: signed apex heights over the base's least-squares plane (normal
    oriented by the base's area vector, so a positively oriented element has both > 0;
    the bottom apex is measured downwards) over the base circumradius (mean distance of
    the base nodes from their centroid); ``lateral``: mean lateral over mean base edge.
    """
    n = family_tables(cell, X.shape[1]).n
    b = X[:, :n]
    c = b.mean(axis=1)
    d = b - c[:, None]
    area = np.cross(d, np.roll(d, -1, axis=1)).sum(axis=1)
    _, _, vt = np.linalg.svd(d)
    u = vt[:, -1] * np.sign(np.einsum("ni,ni->n", vt[:, -1], area))[:, None]
    radius = np.linalg.norm(d, axis=-1).mean(axis=1)
    edge = np.linalg.norm(np.roll(b, -1, axis=1) - b, axis=-1).mean(axis=1)
    out = {"top": np.einsum("ni,ni->n", X[:, n] - c, u) / radius}
    lateral = np.linalg.norm(X[:, n : n + 1] - b, axis=-1).mean(axis=1)
    if cell == "bipyramid":
        out["bottom"] = -np.einsum("ni,ni->n", X[:, n + 1] - c, u) / radius
        lateral = 0.5 * (lateral + np.linalg.norm(X[:, n + 1 : n + 2] - b, axis=-1).mean(axis=1))
    out["lateral"] = lateral / edge
    return out


def star(X: np.ndarray, cell: str) -> np.ndarray:
    """True where the base is the winding-2 star {n/2} (docs/spec.md §1.4): equal edges and
    lateral edges, diagonal-ratio measure ``1 - cos(2π/n)/cos(π/n)``."""
    n = family_tables(cell, X.shape[1]).n
    r = hs.regularity(X, family=cell)
    target = abs(1.0 - math.cos(2.0 * math.pi / n) / math.cos(math.pi / n))
    return (
        (r.base_edge_cv < TOL)
        & (r.lateral_edge_cv < TOL)
        & (np.abs(r.diagonal_ratio - target) < TOL)
    )


def run_set(cell: str, n: int, name: str, H: np.ndarray) -> dict:
    """Smooth one set; what the document reports about it."""
    S, info = hs.smooth(H, method="decomposition", return_info=True, family=cell, untangle="off")
    ok = info.converged
    sh = shape(S[ok], cell)
    med = {k: float(np.median(v)) if v.size else math.nan for k, v in sh.items()}
    spread = {k: (float(v.min()), float(v.max())) if v.size else None for k, v in sh.items()}
    energy_out = hs.energy(S, family=cell)
    energies = np.concatenate([hs.energy(H, family=cell), energy_out])
    q = hs.mean_ratio(S[ok], family=cell)
    stars = S[~ok][star(S[~ok], cell)] if (~ok).any() else S[:0]
    star_h = shape(stars, cell)["top"] if len(stars) else np.zeros(0)
    return {
        "cell": cell,
        "n": n,
        "set": name,
        "size": len(H),
        "invalid_in": int((~info.valid_input).sum()),
        "converged": float(ok.mean()),
        "failed": int((~ok).sum()),
        "failed_invalid_in": int((~ok & ~info.valid_input).sum()),
        "failed_star": len(stars),
        "star_h": float(np.median(star_h)) if star_h.size else math.nan,
        "iterations": float(np.median(info.iterations[ok])) if ok.any() else math.nan,
        "shape": med,
        "spread": spread,
        "mean_ratio": float(np.median(q)) if q.size else math.nan,
        "energy": (float(energies.min()), float(energies.max())),
        "energy_out": (float(energy_out.min()), float(energy_out.max())),
    }


def predicted(n: int, winding: int = 1) -> float:
    """Closed-form limit height ``h/R = sin(2π w/n)^(-1/3)`` of decomposition GETMe on a right
    element over a regular (``w = 1``) or winding-2 star (``w = 2``) base (docs/bipyramids.md).
    """
    return math.sin(2.0 * math.pi * winding / n) ** (-1.0 / 3.0)


def end_state(X: np.ndarray, cell: str) -> str:
    if hs.is_regular(X, tol=TOL, family=cell).all():
        return "regular"
    return "star" if star(X, cell).all() else "other"


def fixed_point(cell: str, n: int) -> dict:
    """Iterate an exactly regular element (apex heights :data:`FIXED_START`) to its limit."""
    H = regular(cell, n, *FIXED_START)[None]
    S = hs.smooth(
        H, method="decomposition", tol=0.0, max_iter=FIXED_STEPS, family=cell, untangle="off"
    )
    T = hs.smooth(S, method="decomposition", tol=0.0, max_iter=1, family=cell, untangle="off")
    sh = {k: float(v[0]) for k, v in shape(S, cell).items()}
    end = end_state(S, cell)
    tet = cell == "pyramid" and n == 3  # the tetrahedron: its own tet, limit the regular tet
    closed = math.sqrt(2.0) if tet else predicted(n, 2 if end == "star" else 1)
    return {
        "cell": cell,
        "n": n,
        "shape": sh,
        "end": end,
        "predicted": closed,
        "mean_ratio": float(hs.mean_ratio(S, family=cell)[0]),
        "energy": float(hs.energy(S, family=cell)[0]),
        "step": float(np.abs(T - S).max() / np.abs(S).max()),
    }


def compute(size: int) -> dict:
    runs = []
    for cell in CELLS:
        for n in NS:
            runs.append(run_set(cell, n, "noise 0.2", noise_set(cell, n, size)))
            runs.append(run_set(cell, n, "random valid", valid_set(cell, n, size)))
    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # one element: starting threads every step would dominate
    try:
        fixed = [fixed_point(cell, n) for cell in CELLS for n in NS]
    finally:
        numba.set_num_threads(threads)
    return {"size": size, "runs": runs, "fixed": fixed}


# --- the document ------------------------------------------------------------------------------

DESIGN = """\
## Design of `family="bipyramid"`

* **Node order** (`(N, n+2, 3)` arrays): base `b_0 … b_{n-1}` in cyclic order,
  counter-clockwise seen from the top apex `a` (index n), then the bottom apex `a'`
  (index n + 1). n = 4 is the octahedron, n = 5 the pentagonal bipyramid (the seed
  paper's decahedron). `hepsmooth.elements.regular_bipyramid(n, circumradius, height)`
  puts the base in z = 0 and the apexes at ±height; n = 4 with height = circumradius is
  the regular octahedron. 5 … 66 nodes (n = 3 … 64), as pyramids take 4 … 65.
* **Decomposition** (BDAMe with both apexes): the virtual node `c` is the base vertex
  centroid; tets `(b_i, b_{i+1}, c, a)` (rows 0 … n−1 of `decompose`), then
  `(b_{i+1}, b_i, c, a')` (rows n … 2n−1); 2n tets, all positive for a convex positively
  oriented bipyramid. n = 3 uses the centre too (6 tets), unlike the tetrahedron, which
  is its own tet. A base node is in 4 tets, each apex in n.
* **Energy, mean ratio**: the means over the 2n tets (docs/spec.md §2.2, §2.3). The
  regular octahedron's tets are trirectangular with equal legs: mean ratio
  `(4/3)·2^(-2/3) = 0.839947`, energy `1/√3 = 0.577350`.
* **Volume**: the sum of the 2n tet volumes (= the volume enclosed by the 2n boundary
  triangles); the regular octahedron of circumradius R has `4R³/3`. **Valid**: all 2n
  tets positive; no corner tets are added (a square pyramid's VTK base corners are not
  used for the octahedron).
* **Regularity**: the six measures of docs/spec.md §2.4 with the lateral-edge CV over
  all 2n lateral edges (both apexes; with both apexes on the axis this forces equal
  heights) and the apex offset the larger of the two apexes'. `is_regular` as for
  pyramids: all six < tol and positive volume (an element with both apexes on the same
  side has volume ≤ 0). As for pyramids, the height itself is free.
* **Smoothing**: `smooth(..., family="bipyramid")` normalizes with the 3n edges (base,
  top lateral, bottom lateral) and the centroid of all n + 2 nodes (docs/spec.md §3).
* **Pyramids only**: the paper's five transformations, `normals`, `face_centroids`
  and `center="diagonals"` are defined for pyramids; with `family="bipyramid"` they
  raise `ValueError` (bipyramids take `method="decomposition"`, the default, and
  `center="centroid"` or an array of centres).
* **Kernels**: the same kernels as for pyramids; the regularity and volume kernels take
  the base size n and treat nodes n … k−1 as apexes. Pyramid results are bit for bit
  those of before. The tables: `hepsmooth.elements.pyramids.bipyramid_decomposition`,
  `bipyramid_edges`; `hepsmooth.elements.families.family_tables(family, nodes)`.
* **Reference**: `hepsmooth.testing.reference_bipyramid` (NumPy, written from this
  text); tests in `tests/elements/test_bipyramids.py`."""


def _h(x: float) -> str:
    return "–" if math.isnan(x) else f"{x:.6f}"


def _row(r: dict) -> list[str]:
    s = r["shape"]
    failed = r["failed"]
    end = "–"
    if failed:
        end = f"{failed} ({r['failed_star']} star, {r['failed_invalid_in']} invalid in)"
        if r["failed_star"]:
            end += f"; star h/R {r['star_h']:.4f}"
    return [
        r["cell"],
        str(r["n"]),
        r["set"],
        f"{r['invalid_in']}/{r['size']}",
        percent(r["converged"]),
        compact(r["iterations"]),
        _h(s.get("top", math.nan)),
        _h(s["bottom"]) if "bottom" in s else "–",
        _h(s.get("lateral", math.nan)),
        compact(r["mean_ratio"], 4),
        end,
        f"{r['energy'][0]:.4f} – {_energy_max(r['energy'][1])}",
    ]


def _below_one(x: float) -> str:
    """``x`` close to 1 written so that ``x < 1`` stays visible (``1 − 3.2e-05``)."""
    return f"{x:.6f}" if x < 0.9999995 or x >= 1.0 else f"1 − {1.0 - x:.1e}"


def _residual(x: float) -> str:
    return "rounding (≤ 1e-15)" if x <= 1e-15 else f"{x:.1e}"


def _energy_max(x: float) -> str:
    return _below_one(x) if x > 0.99995 else f"{x:.4f}"


def _list(ns: Sequence[int]) -> str:
    return ", ".join(map(str, ns)) if ns else "none"


def _family_finding(cell: str, runs: list[dict]) -> str:
    by_n = {n: [r for r in runs if r["cell"] == cell and r["n"] == n] for n in NS}
    full = [n for n in NS if all(r["converged"] == 1.0 for r in by_n[n])]
    none = [n for n in NS if all(r["converged"] == 0.0 for r in by_n[n])]
    part = [n for n in NS if n not in full and n not in none]
    text = f"* **{cell}s**: 100 % of both sets become regular for n = {_list(full)}"
    for n in part:
        shares = "; ".join(
            f"{percent(r['converged'])} % of the {r['set']} set"
            + (
                f" ({r['failed']} fail: {r['failed_star']} end in the winding-2 star, "
                f"{r['failed_invalid_in']} were invalid on input)"
                if r["failed"]
                else ""
            )
            for r in by_n[n]
        )
        text += f"; n = {n}: {shares}"
    if none:
        failed = sum(r["failed"] for n in none for r in by_n[n])
        starred = sum(r["failed_star"] for n in none for r in by_n[n])
        text += (
            f"; **none** for n = {_list(none)}: {starred} of the {failed} elements end in the "
            "winding-2 star (equal edges, the base wound twice round the star polygon {n/2}; "
            "n = 8: a doubly covered square)"
        )
    return text + "."


def _findings(res: dict) -> list[str]:
    runs, fixed = res["runs"], {(f["cell"], f["n"]): f for f in res["fixed"]}
    out = [_family_finding(cell, runs) for cell in CELLS]
    sym = max(
        abs(fixed["bipyramid", n]["shape"]["top"] - fixed["bipyramid", n]["shape"]["bottom"])
        for n in NS
    )
    conv = [r for r in runs if r["cell"] == "bipyramid" and r["converged"] > 0]
    asym = max(abs(r["shape"]["top"] - r["shape"]["bottom"]) for r in conv) if conv else math.nan
    out.append(
        "* **The bipyramid limit is symmetric**: from an exactly regular base with apex "
        f"heights {FIXED_START[0]} and {FIXED_START[1]} × circumradius, both apexes end at the "
        f"same height (largest difference {sym:.1e}, n = 3..8); over the converged elements "
        f"of the random sets, the medians of top and bottom h/R differ by at most {asym:.1e}. "
        "A converged element is a regular bipyramid: regular planar base, both apexes on its "
        "axis at equal heights, the height fixed by n."
    )
    dev = max(abs(f["shape"]["top"] - f["predicted"]) for f in res["fixed"] if f["end"] != "other")
    med = [r for r in runs if r["converged"] > 0 and not (r["cell"] == "pyramid" and r["n"] == 3)]
    dev_runs = max(abs(r["shape"]["top"] - predicted(r["n"])) for r in med) if med else math.nan
    out.append(
        "* **The limit height is h/R = sin(2π/n)^(-1/3), for pyramids and bipyramids alike** "
        "(except the tetrahedron, n = 3 pyramid, whose limit is the regular tet, h/R = √2). "
        "Why: on a right element over a regular base, the face opposite a base node in each "
        "BDAMe tet contains the axis, so the base nodes move radially only, by "
        "σ·sqrt(R h)·sin(2π/n) per step (the bottom tets, mirror images of the top ones, "
        "move them the same way); the face opposite the apex lies in the base, so the apex "
        "moves along the axis by σ·R·sqrt(sin(2π/n)). The shape is fixed when the moves are "
        "in proportion, Δh/h = ΔR/R, which gives the formula, independent of σ. Measured: "
        f"the fixed points agree with it to {_residual(dev)} and the medians of the converged "
        f"sets to {_residual(dev_runs)} (they stop at tol {TOL:g}). So n = 3 and n = 6 "
        f"bipyramids share h/R = {predicted(6):.6f} (sin 120° = sin 60°), though not their "
        "shape."
    )
    o = fixed["bipyramid", 4]["shape"]
    p4 = fixed["pyramid", 4]["shape"]["top"]
    is_oct = abs(o["top"] - OCTAHEDRON) < SAME and abs(o["lateral"] - 1.0) < SAME
    out.append(
        f"* **n = 4**: the limit has h/R = {o['top']:.6f} (top) and {o['bottom']:.6f} "
        f"(bottom), lateral/base = {o['lateral']:.6f}: "
        + (
            "**the regular octahedron** (apex height = circumradius, all 12 edges equal), "
            if is_oct
            else "**not** the regular octahedron (h/R = 1), "
        )
        + f"not the hexagonal pyramid's {HEPTAHEDRON_LIMIT} of docs/regularization.md, which is "
        f"the n = 6 value of the same formula. The square pyramid's limit, h/R = {p4:.6f}, is "
        "half an octahedron."
    )
    f8 = fixed["bipyramid", 8]
    if f8["end"] != "regular":
        where = {
            "star": "ends in the winding-2 star",
            "other": f"has not settled after {FIXED_STEPS} steps",
        }[f8["end"]]
        out.append(
            f"* **n = 8**: the regular shape (h/R = {predicted(8):.6f}) is a fixed point by "
            "symmetry but not an attractor: even the exactly regular start leaves it through "
            f"rounding and {where} (h/R = {f8['shape']['top']:.6f}); for the bipyramid the "
            "doubly covered square makes a doubly covered regular octahedron, which passes "
            "`valid` but not `is_regular`."
        )
    stars = [r for r in runs if r["failed_star"]]
    if stars:
        dev_star = max(abs(r["star_h"] - predicted(r["n"], 2)) for r in stars)
        out.append(
            "* **The star ends follow the same formula** with the star's angle: h/R = "
            f"sin(4π/n)^(-1/3) ({predicted(7, 2):.4f} for n = 7, 1 for n = 8); the medians of "
            f"the star ends differ from it by at most {_residual(dev_star)}."
        )
    lo = min(r["energy"][0] for r in runs)
    hi = max(r["energy"][1] for r in runs)
    inside = lo > 0.0 and hi < 1.0
    out.append(
        f"* **Theorem 2.1 bound**: over all {2 * len(NS) * 2 * res['size']} inputs and their "
        f"outputs (both families, n = 3..8), the energy lies in [{lo:.6f}, {_below_one(hi)}]: "
        + ("strictly inside (0, 1)" if inside else "**not** strictly inside (0, 1)")
        + ", invalid inputs of the noise sets included."
    )
    return out


def render(res: dict, seconds: float, command: str) -> str:
    lines = [
        f"Generated by `{COMMAND}` — do not edit by hand.",
        "",
        '# Bipyramids (`family="bipyramid"`)',
        "",
        "n-gonal bipyramids at element level: the seed paper's octahedron (n = 4) and "
        "decahedron (n = 5) and their relatives, regularized with decomposition GETMe.",
        "",
        f"* Command: `{command}` (regenerates this file).",
        f"* N = {res['size']} per set and n; sets: regular elements (circumradius 1, apex heights "
        f"1) plus Gaussian node noise {NOISE} × circumradius (seed {SEEDS['noise']}), and random "
        f"valid star-shaped elements (`hepsmooth.testing.samples.random_valid`, the model of "
        f"docs/regularization.md, seed {SEEDS['random valid']}); `numpy.random.default_rng`.",
        f'* Smoothing: `hepsmooth.smooth(H, method="decomposition", family=...)` with the '
        f"defaults σ = {DECOMPOSITION_SIGMA:g}, tol = {TOL:g}, max_iter = {MAX_ITER}; float64.",
        f"* Versions: hepsmooth {hs.__version__}, numba {numba.__version__}, numpy "
        f"{np.__version__}, Python {platform.python_version()}.",
        f"* Run time (the only non-deterministic line): {seconds:.0f} s with "
        f"{numba.get_num_threads()} numba threads.",
        "",
        DESIGN,
        "",
        "## Findings (measured)",
        "",
        *_findings(res),
        "",
        "## Results per family, n and set",
        "",
        "Regular = all six measures below tol and positive volume (`SmoothInfo.converged`). "
        "`iterations`: median of the converged elements. `h/R`: median signed apex height "
        "above (top) / below (bottom) the base's least-squares plane over the base "
        "circumradius, of the converged elements; `lateral/base`: mean lateral over mean base "
        "edge; `q`: median mean ratio at the end. `not regular`: failures, of them ending in "
        "the winding-2 star and invalid on input. `energy`: range over inputs and outputs.",
        "",
        *markdown_table(
            [
                "cell",
                "n",
                "set",
                "invalid in",
                "% regular",
                "iterations",
                "h/R top",
                "h/R bottom",
                "lateral/base",
                "q",
                "not regular",
                "energy",
            ],
            [_row(r) for r in res["runs"]],
        ),
        "",
        "## Fixed points",
        "",
        f"Exactly regular base, apex heights {FIXED_START[0]} (top) and {FIXED_START[1]} "
        f"(bottom) × circumradius, {FIXED_STEPS} steps with tol 0. `end`: regular, the "
        "winding-2 star, or other. `sin(2πw/n)^(-1/3)`: the closed form (w = 1 regular base, "
        "w = 2 star; √2 for the tetrahedron). `last step`: largest node move of one more step "
        "over the element size (0 up to rounding = a fixed point).",
        "",
        *markdown_table(
            [
                "cell",
                "n",
                "end",
                "h/R top",
                "h/R bottom",
                "sin(2πw/n)^(-1/3)",
                "lateral/base",
                "mean ratio",
                "energy",
                "last step",
            ],
            [
                [
                    f["cell"],
                    str(f["n"]),
                    f["end"],
                    _h(f["shape"]["top"]),
                    _h(f["shape"]["bottom"]) if "bottom" in f["shape"] else "–",
                    _h(f["predicted"]),
                    _h(f["shape"]["lateral"]),
                    f"{f['mean_ratio']:.6f}",
                    f"{f['energy']:.6f}",
                    compact(f["step"]),
                ]
                for f in res["fixed"]
            ],
        ),
        "",
        "## Regenerating",
        "",
        f"`{COMMAND}` from the repository root rewrites this file (`--n` sets the elements per "
        'set, `--out` the path). The tests of `family="bipyramid"` are '
        "`tests/elements/test_bipyramids.py`; a smoke test of this tool is "
        "`tools/tests/test_bipyramids.py`.",
        "",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog=COMMAND, description=__doc__.split("\n")[0])
    p.add_argument(
        "--n", type=int, default=N_DEFAULT, help=f"elements per set (default {N_DEFAULT})"
    )
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the document to write")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    res = compute(args.n)
    seconds = time.perf_counter() - t0
    args.out.write_text(render(res, seconds, " ".join([COMMAND, *argv])), encoding="utf-8")
    print(f"wrote {args.out} in {seconds:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

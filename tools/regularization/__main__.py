"""Command line: ``python -m tools.regularization [--n N] [--quick] [--out-dir DIR] ...``."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from .compute import compute
from .data import (
    COMMAND,
    DECOMPOSITION_SIGMAS,
    DEFAULT_OUT,
    DOC_NAME,
    FACE_NORMAL,
    N_FULL,
    N_QUICK,
    PAPER_MAX_ITER,
    PAPER_RUN_METHODS,
    PAPER_SIGMAS,
    STRESS_SIGMAS,
    Config,
)
from .figures import pyplot, write_figures
from .render import render


def _floats(text: str) -> tuple[float, ...]:
    """A comma list of numbers."""
    return tuple(float(t) for t in text.split(",") if t.strip())


def _names(text: str) -> tuple[str, ...]:
    """A comma list of the paper's methods; (1) is always added (the findings need it)."""
    chosen = tuple(t.strip() for t in text.split(",") if t.strip())
    unknown = set(chosen) - set(PAPER_RUN_METHODS)
    if unknown:
        raise argparse.ArgumentTypeError(
            f"unknown method(s) {sorted(unknown)}; use {', '.join(PAPER_RUN_METHODS)}"
        )
    return tuple(dict.fromkeys((FACE_NORMAL, *chosen)))


def parse_args(argv: Sequence[str] | None) -> tuple[Config, argparse.Namespace]:
    """The study's configuration and the other options (``out_dir``)."""
    p = argparse.ArgumentParser(
        prog=COMMAND,
        description="Regularization study: which transformation regularizes heptahedra, for "
        "which σ. Writes docs/regularization.md and docs/figures/regularization_*.png.",
    )
    p.add_argument(
        "--n",
        type=int,
        default=None,
        help=f"elements per main set (default {N_FULL}, {N_QUICK} with --quick)",
    )
    p.add_argument("--quick", action="store_true", help=f"smoke test: N = {N_QUICK}")
    p.add_argument(
        "--out-dir",
        type=Path,
        default=DEFAULT_OUT,
        help="directory of the document; figures go to OUT_DIR/figures",
    )
    p.add_argument("--decomposition-sigmas", type=_floats, default=DECOMPOSITION_SIGMAS)
    p.add_argument("--paper-sigmas", type=_floats, default=PAPER_SIGMAS)
    p.add_argument("--stress-sigmas", type=_floats, default=STRESS_SIGMAS)
    p.add_argument("--paper-max-iter", type=int, default=PAPER_MAX_ITER)
    p.add_argument(
        "--paper-methods",
        type=_names,
        default=PAPER_RUN_METHODS,
        help=f"comma list of the paper's methods to run ({FACE_NORMAL} always runs)",
    )
    args = p.parse_args(argv)
    n = args.n if args.n is not None else (N_QUICK if args.quick else N_FULL)
    cfg = Config(
        n=n, quick=args.quick, decomposition_sigmas=args.decomposition_sigmas,
        paper_sigmas=args.paper_sigmas, stress_sigmas=args.stress_sigmas,
        paper_max_iter=args.paper_max_iter, paper_methods=args.paper_methods,
    )  # fmt: skip
    return cfg, args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study and write the document and figures; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cfg, args = parse_args(argv)
    pyplot()  # fail early, before the long computation, if matplotlib is missing
    t0 = time.perf_counter()
    r = compute(cfg)
    doc_dir = args.out_dir
    figs = write_figures(r, doc_dir / "figures")
    r["seconds"] = time.perf_counter() - t0
    r["command"] = " ".join([COMMAND, *argv])
    doc = doc_dir / DOC_NAME
    doc.write_text(render(r, figs, doc_dir), encoding="utf-8")
    print(f"wrote {doc} and {len(figs)} figures in {r['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The ``hepsmooth`` command line: a thin shell over the public API.

Argument parsing only imports the standard library; numpy/numba (and VTK) are
imported inside the sub-command that needs them, so ``hepsmooth --help`` is
instant. User errors print one line to stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

EXIT_USER_ERROR = 2

METHODS = ("bdame", "getme", "apex", "centroid", "apex-centroid", "apex-centroid-fixed-base")


def _cmd_examples(args: argparse.Namespace) -> int:
    """Transform the paper's example heptahedra and print energy/quality before and after."""
    import json

    import numpy as np

    import hepsmooth as hs

    try:
        with open(args.file, encoding="utf-8") as fh:
            data = json.load(fh)
        examples = {k: np.asarray(v, dtype=np.float64) for k, v in data["heptahedra"].items()}
    except FileNotFoundError:
        raise UserError(f"{args.file}: no such file") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise UserError(f"{args.file}: not a paper examples file ({exc})") from None
    names = list(examples)
    H = np.stack([examples[k] for k in names])
    T = hs.transform(H, args.method, sigma=args.sigma, orientation=args.orientation)
    S, info = hs.smooth(H, return_info=True)
    cols = [
        ("energy", hs.energy(H)),
        ("q", hs.mean_ratio(H)),
        (f"energy {args.method}", hs.energy(T)),
        (f"q {args.method}", hs.mean_ratio(T)),
        ("energy smooth", hs.energy(S)),
        ("q smooth", hs.mean_ratio(S)),
    ]
    print(f"{'element':<8}" + "".join(f"{c:>22}" for c, _ in cols) + f"{'iterations':>12}")
    for i, name in enumerate(names):
        vals = "".join(f"{col[i]:>22.4f}" for _, col in cols)
        print(f"{name:<8}{vals}{info.iterations[i]:>12d}")
    print(
        f"one step of {args.method!r} (sigma {args.sigma}, {args.orientation} orientation); "
        f"'smooth' = hepsmooth.smooth(H): {info.summary()}"
    )
    return 0


class UserError(Exception):
    """An error in the user's input: printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hepsmooth",
        description="Regularize and smooth finite elements with GETMe (heptahedra and more).",
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser(
        "examples",
        help="transform the paper's example heptahedra and print energy and quality",
        description=_cmd_examples.__doc__,
    )
    p.add_argument("file", nargs="?", default="data/paper_examples.json", help="examples JSON")
    p.add_argument("--method", choices=METHODS, default="getme", help="transformation")
    p.add_argument("--sigma", type=float, default=0.1, help="scaling factor σ (default 0.1)")
    p.add_argument(
        "--orientation", choices=("consistent", "paper"), default="paper", help="normal formulas"
    )
    p.set_defaults(func=_cmd_examples)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        from . import __version__

        print(__version__)
        return 0
    if args.command is None:
        parser.print_help()
        return EXIT_USER_ERROR
    try:
        return args.func(args)
    except (UserError, ValueError, TypeError, OSError) as exc:
        print(f"hepsmooth {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR


if __name__ == "__main__":
    sys.exit(main())

"""``hepsmooth examples [FILE]``: the paper's example heptahedra, before and after."""

from __future__ import annotations

import argparse

from ...methods import PAPER_METHODS, TRANSFORMATIONS
from ..common import compile_notice
from ..options import method_option, orientation_option

NAME = "examples"
HELP = "Transform the paper's example heptahedra and print energy/quality before and after."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "file",
        nargs="?",
        default=None,
        help="examples JSON (default: the paper's examples shipped with hepsmooth)",
    )
    method_option(p, TRANSFORMATIONS, PAPER_METHODS[0])  # the paper's (1)
    p.add_argument("--sigma", type=float, default=0.1, help="scaling factor σ (default 0.1)")
    orientation_option(p, "paper")


def run(args: argparse.Namespace) -> int:
    from .. import text

    compile_notice(False)
    print(text.paper_examples_table(args.file, args.method, args.sigma, args.orientation))
    return 0

"""The options several sub-commands share, added to a command's parser.

Building the parser imports no numba: the smoothing options come from the library's option
dataclasses (:mod:`hepsmooth.mesh.options`, :mod:`hepsmooth.mesh.phases`), which are pure
Python, so their flags, choices, defaults and help have one home.
"""

from __future__ import annotations

import argparse


def method_option(p: argparse.ArgumentParser, choices: tuple[str, ...], default: str) -> None:
    """``--method``, its choices and default from the method table."""
    p.add_argument(
        "--method",
        choices=choices,
        default=default,
        help=f"default: {default}; 'hepsmooth methods' lists what each does",
    )


def orientation_option(p: argparse.ArgumentParser, default: str) -> None:
    """``--orientation`` of the paper's methods (docs/spec.md §1.1)."""
    p.add_argument(
        "--orientation",
        choices=("consistent", "paper"),
        default=default,
        help=f"face normals of the paper's methods: consistent, or paper's printed formulas "
        f"(default {default})",
    )


def io_arguments(p: argparse.ArgumentParser, what: str) -> None:
    """The ``input`` and ``output`` positionals of a command that turns one file into another."""
    p.add_argument("input", help=f"input {what}")
    p.add_argument("output", help=f"output {what}; written atomically, never the input")


def encoding_options(p: argparse.ArgumentParser) -> None:
    """How a mesh output is encoded: by default as the input file was (docs/spec.md §4)."""
    p.add_argument(
        "--output-format",
        metavar="NAME",
        help="format by name instead of by extension: vtu, vtk, gmsh (msh 4.1), gmsh22,"
        " xdmf, abaqus, ... (default: from the extension)",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--ascii",
        dest="binary",
        action="store_false",
        default=None,
        help="write ASCII (default: as the input file, else the format's default)",
    )
    g.add_argument("--binary", dest="binary", action="store_true", help="write binary")
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--float32",
        dest="points_dtype",
        action="store_const",
        const="float32",
        default=None,
        help="float32 coordinates, and smooth computes in float32 (default: as the input)",
    )
    g.add_argument("--float64", dest="points_dtype", action="store_const", const="float64",
                   help="float64 coordinates, and smooth computes in float64")  # fmt: skip
    p.add_argument("--pieces", type=int, default=None,
                   help=".pvtu output: number of .vtu pieces (default: as the input, else one"
                   " per core)")  # fmt: skip


def report_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--report REPORT.html``: the HTML report of ``what``."""
    p.add_argument(
        "--report",
        metavar="REPORT.html",
        help=f"also write a self-contained HTML {what}: tables, histograms, renders"
        " (needs the [plot] extra)",
    )


def json_option(p: argparse.ArgumentParser) -> None:
    """``--json``: the command's report as JSON."""
    p.add_argument(
        "--json", action="store_true", help="print the report as JSON (the same numbers)"
    )


def add_flags(p: argparse.ArgumentParser, flags: list[tuple[str, dict]]) -> None:
    """Add ``[(flag, argparse keywords)]`` (``hepsmooth.mesh.options.flags``, ...)."""
    for flag, kw in flags:
        p.add_argument(flag, **kw)


def metric_options(p: argparse.ArgumentParser, mesh: str) -> None:
    """``--metric NAME[,NAME...]`` and ``--require NAME<=X,...``: solver metrics of
    ``mesh`` per cell type and a gate on them (docs/spec.md §9.4)."""
    p.add_argument(
        "--metric",
        metavar="NAME[,NAME...]",
        help=f"also report these metrics of {mesh} per cell type: cells where defined,"
        " min/mean/max (an unknown name lists the known ones)",
    )
    p.add_argument(
        "--require",
        metavar="NAME<=X,...",
        help=f"check every cell of {mesh} against these bounds (<=, >=, <, >; e.g."
        " 'scaled-jacobian>=0.2,non-orthogonality<=65'; their metrics are reported too):"
        " one line each, and exit status 4 if any cell fails one",
    )

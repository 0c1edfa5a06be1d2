"""``hepsmooth transform IN OUT``: steps of an element transformation on a batch file."""

from __future__ import annotations

import argparse

from ...methods import DEFAULT_TRANSFORMATION, TRANSFORMATIONS
from ..common import UserError, check_output, check_report, compile_notice
from ..options import io_arguments, method_option, orientation_option, report_option

NAME = "transform"
HELP = "Apply an element transformation to a batch (N, n+1, 3) in .npy/.npz."


def add_arguments(p: argparse.ArgumentParser) -> None:
    io_arguments(p, "batch (.npy / .npz)")
    method_option(p, TRANSFORMATIONS, DEFAULT_TRANSFORMATION)
    p.add_argument(
        "--sigma",
        type=float,
        default=None,
        help="scaling factor σ (default: the method's, see 'hepsmooth methods')",
    )
    p.add_argument("--iterations", type=int, default=1, help="number of steps (default 1)")
    p.add_argument(
        "--normalize",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="after each step, move each element back to its centroid and mean edge length,"
        " as smooth does (default); --no-normalize: the paper's raw steps, which grow or"
        " shrink the elements",
    )
    orientation_option(p, "consistent")
    report_option(p, "report of the batch")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    import hepsmooth as hs

    from ...elements.steps import BeyondFloatRange, transform_steps
    from ...io import read, write
    from ...mesh.results import MeshHistory

    check_output(args.input, args.output)
    H = read(args.input)
    if not isinstance(H, np.ndarray):
        raise UserError(
            f"{args.input}: holds a mesh, not an element batch (use 'hepsmooth smooth')"
        )
    if args.iterations < 0:
        raise UserError(f"--iterations must be >= 0, got {args.iterations}")
    sigma = hs.methods.default_sigma(args.method) if args.sigma is None else args.sigma
    check_report(args.report, args.input, args.output)
    compile_notice(False)
    before = (hs.mean_ratio(H), hs.energy(H))
    history = MeshHistory()
    history.add("start", 0, float(before[0].mean()), float(before[0].min()))
    try:
        T, means, mins = transform_steps(H, args.method, args.iterations, sigma=sigma,
                                         orientation=args.orientation,
                                         normalize=args.normalize)  # fmt: skip
    except BeyondFloatRange as exc:  # the raw steps' doing, not the input's
        raise UserError(
            f"step {exc.step} of {args.method!r} left coordinates beyond float range: the"
            " raw steps grow the elements geometrically; drop --no-normalize"
        ) from None
    for step, (mean, minimum) in enumerate(zip(means, mins, strict=True), start=1):
        history.add("transform", step, mean, minimum)
    if args.iterations:
        history.keep()  # every step's result replaces the last: the output is the last
    write(args.output, T)
    if args.report:
        from ...report.html import write_batch_report

        write_batch_report(args.report, H, T, history, method=args.method, sigma=sigma,
                           source=args.input, output=args.output)  # fmt: skip
    after = (hs.mean_ratio(T), hs.energy(T))
    print(f"{len(H)} elements, {args.iterations} step(s) of {args.method!r}, sigma {sigma:g}")
    for name, b, a in (("mean ratio", before[0], after[0]), ("energy", before[1], after[1])):
        print(f"  {name:<11} mean {b.mean():.4f} -> {a.mean():.4f}", end="")
        print(f"   min {b.min():.4f} -> {a.min():.4f}")
    print(f"wrote {args.output}")
    if args.report:
        print(f"wrote {args.report}")
    return 0

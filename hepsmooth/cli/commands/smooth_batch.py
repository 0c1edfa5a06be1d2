"""``hepsmooth smooth-batch IN OUT``: element batches larger than memory, through Dask.

The batch is read chunk by chunk from a ``.npy`` file (memory-mapped) or a ``.zarr``
store, transformed or smoothed by :mod:`hepsmooth.dask`, and written chunk by chunk to
the output under a temporary name, renamed into place when complete. Dask runs it on
its local threads, on a ``LocalCluster`` of ``--workers`` processes, or on the cluster at
``--scheduler ADDRESS`` (whose workers must see both paths).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

from ...errors import InputError
from ...methods import DEFAULT_TRANSFORMATION, DEFAULT_UNTANGLE, TRANSFORMATIONS, UNTANGLE_MODES
from ..common import UserError
from ..options import method_option

NAME = "smooth-batch"
HELP = "Transform or smooth an element batch larger than memory (.npy / .zarr) on Dask."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", help="batch (N, k, 3): a .npy file or a .zarr store")
    p.add_argument("output", help="result: a .npy file or a .zarr store")
    method_option(p, TRANSFORMATIONS, DEFAULT_TRANSFORMATION)
    p.add_argument(
        "--sigma", type=float, default=None, help="scaling factor σ (default: the method's)"
    )
    p.add_argument("--iterations", type=int, default=0,
                   help="transformation steps; 0 (default): smooth until regular")  # fmt: skip
    p.add_argument("--max-iter", type=int, default=1000, help="smooth: most steps (default 1000)")
    p.add_argument("--family", "--cell", dest="family", choices=("pyramid", "bipyramid"),
                   default="pyramid",
                   help="element family (default pyramid; --cell: its old name)")  # fmt: skip
    p.add_argument("--untangle", choices=UNTANGLE_MODES, default=DEFAULT_UNTANGLE,
                   help="smooth: auto: first blend each tangled element (inverted, or its base"
                   " wound twice) toward the regular element, then iterate; off: iterate it as"
                   " it is (default auto)")  # fmt: skip
    p.add_argument("--chunk", type=int, default=None,
                   help="elements per chunk (default: the store's chunks, else 8192)")  # fmt: skip
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler")
    p.add_argument("--workers", type=int, default=0,
                   help="start a LocalCluster of this many worker processes")  # fmt: skip
    p.add_argument("--threads", type=int, default=1, help="numba threads per task (default 1)")
    p.add_argument("--progress", action="store_true",
                   help="progress bar on stderr even when it is no terminal")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    try:
        import hepsmooth.dask as hd
    except ImportError as exc:  # the optional extra is not installed
        raise UserError(
            f"smooth-batch needs Dask ({exc.name} is missing): pip install 'hepsmooth[dask]'"
        ) from None
    src, dst = Path(args.input), Path(args.output)
    for path, what in ((src, "input"), (dst, "output")):
        if path.suffix.lower() not in (".npy", ".zarr"):
            raise UserError(f"{what} {path}: smooth-batch reads and writes .npy or .zarr")
    if src.resolve() == dst.resolve():
        raise UserError(f"output {dst} is the input; choose another output path")
    if not src.exists():
        raise UserError(f"no such batch: {src}")
    if args.chunk is not None and args.chunk < 1:
        raise UserError(f"--chunk must be >= 1 elements, got {args.chunk}")
    if args.iterations < 0:
        raise UserError(f"--iterations must be >= 0, got {args.iterations}")
    # Bad files and arguments raise the library's input errors (the element checks that
    # build the graph: recognised by where they are raised); main() reports them.
    H = hd.open_batch(src, args.chunk, family=args.family)
    out = _pipeline(hd, H, args)
    with _scheduler(args) as client:
        t0 = time.perf_counter()
        try:
            hd.save_batch(out, dst, client=client, progress=args.progress or sys.stderr.isatty())
        except InputError as exc:  # a chunk's coordinates: name the input
            raise UserError(f"{src}: {exc}") from None
        seconds = time.perf_counter() - t0
    n = H.shape[0]
    what = f"{args.iterations} step(s) of" if args.iterations else "smooth with"
    print(f"{n} elements in {len(H.chunks[0])} chunks, {what} {args.method!r}: {seconds:.1f} s"
          f" ({n / max(seconds, 1e-9):.3g} elements/s)")  # fmt: skip
    print(f"wrote {dst}")
    return 0


def _pipeline(hd, H, args: argparse.Namespace):
    """The lazy result: ``--iterations`` transformation steps, or ``smooth``."""
    kw = dict(method=args.method, sigma=args.sigma, family=args.family, threads=args.threads)
    if not args.iterations:
        return hd.smooth(H, max_iter=args.max_iter, untangle=args.untangle, **kw)
    out = H
    for _ in range(args.iterations):
        out = hd.transform(out, **kw)
    return out


@contextlib.contextmanager
def _scheduler(args: argparse.Namespace):
    """``None`` (Dask's local threads) or a ``distributed.Client`` for the run."""
    if not args.scheduler and not args.workers:
        yield None
        return
    from distributed import Client, LocalCluster

    if args.scheduler:
        with Client(args.scheduler) as client:
            yield client
        return
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=":0",
                      processes=True) as cluster, Client(cluster) as client:  # fmt: skip
        yield client

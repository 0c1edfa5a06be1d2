"""``hepsmooth smooth-batch``: element batches larger than memory, streamed through Dask.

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

from ..errors import InputError


def run_batch(args: argparse.Namespace, user_error: type[Exception]) -> int:
    """The command's body (``args`` from ``app._add_smooth_batch``)."""
    try:
        import hepsmooth.dask as hd
    except ImportError as exc:  # the optional extra is not installed
        raise user_error(
            f"smooth-batch needs Dask ({exc.name} is missing): pip install 'hepsmooth[dask]'"
        ) from None
    src, dst = Path(args.input), Path(args.output)
    for path, what in ((src, "input"), (dst, "output")):
        if path.suffix.lower() not in (".npy", ".zarr"):
            raise user_error(f"{what} {path}: smooth-batch reads and writes .npy or .zarr")
    if src.resolve() == dst.resolve():
        raise user_error(f"output {dst} is the input; choose another output path")
    if not src.exists():
        raise user_error(f"no such batch: {src}")
    if args.chunk is not None and args.chunk < 1:
        raise user_error(f"--chunk must be >= 1 elements, got {args.chunk}")
    if args.iterations < 0:
        raise user_error(f"--iterations must be >= 0, got {args.iterations}")
    # Bad files and arguments raise the library's input errors (the element checks that
    # build the graph: recognised by where they are raised); main() reports them.
    H = hd.open_batch(src, args.chunk, family=args.family)
    out = _pipeline(hd, H, args)
    with _scheduler(args) as client:
        t0 = time.perf_counter()
        try:
            hd.save_batch(out, dst, client=client, progress=args.progress or sys.stderr.isatty())
        except InputError as exc:  # a chunk's coordinates: name the input
            raise user_error(f"{src}: {exc}") from None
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

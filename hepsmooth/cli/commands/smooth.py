"""``hepsmooth smooth IN OUT``: smooth a volume mesh and print the before/after table.

One process (``smooth_mesh``), or with ``--parts K`` the partitioned driver on Dask; a
``.pvtu`` to ``.pvtu`` with ``--parts`` is smoothed piece by piece by the workers.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING

from ...methods import DEFAULT_MESH_METHOD, MESH_METHODS
from .. import signals
from ..common import (
    EXIT_STILL_INVALID,
    UserError,
    check_metric_options,
    check_output,
    check_report,
    compile_notice,
    encoding,
    metric_report,
    read_mesh,
    requirements_status,
    write_report,
)
from ..options import (
    add_flags,
    encoding_options,
    io_arguments,
    json_option,
    method_option,
    metric_options,
    report_option,
)

if TYPE_CHECKING:  # numpy is imported where it is used: --help stays fast
    import numpy as np

NAME = "smooth"
HELP = "Smooth a volume mesh with GETMe (or the smart Laplacian) and print a quality table."

#: Most worker processes per core that ``--parts`` starts on this machine (no --scheduler).
LOCAL_PARTS_PER_CORE = 8


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ...mesh.options import NodePolicy, ObjectiveChoice, RunFlags, TargetChoice, flags
    from ...mesh.phases import phase_flags

    io_arguments(p, "mesh (.vtu, .vtk, or any format meshio reads)")
    encoding_options(p)
    method_option(p, MESH_METHODS, DEFAULT_MESH_METHOD)
    add_flags(p, phase_flags())
    p.add_argument("--parts", type=int, default=None,
                   help="split the mesh into this many parts smoothed on Dask workers (a"
                   " LocalCluster unless --scheduler; needs hepsmooth[dask])")  # fmt: skip
    p.add_argument("--scheduler", metavar="ADDRESS", help="--parts: a running Dask scheduler")
    add_flags(p, flags(NodePolicy))
    p.add_argument("--free-interfaces", dest="interfaces", action="store_const", const="slide",
                   help=argparse.SUPPRESS)  # the old spelling of --interfaces slide  # fmt: skip
    p.add_argument("--hold", "--fixed", dest="hold", metavar="FILE",
                   help="node ids to hold: one per line, or a .npy file")  # fmt: skip
    p.add_argument("--hold-mask", "--fixed-mask", dest="hold_mask", metavar="NAME",
                   help="point-data array: non-zero nodes are held")  # fmt: skip
    add_flags(p, flags(TargetChoice))
    add_flags(p, flags(RunFlags))
    add_flags(p, flags(ObjectiveChoice))
    p.add_argument(
        "--displace",
        metavar="NAME",
        help="morph: the point-data vector array NAME moves the nodes where it is not zero"
        " (and the held nodes); the others follow by its harmonic extension, then untangle"
        " and smooth",
    )
    p.add_argument(
        "--steps",
        type=int,
        default=1,
        help="--displace: apply it in this many increments, untangling and smoothing after"
        " each (default 1)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    metric_options(p, "the smoothed mesh (before -> after)")
    json_option(p)
    report_option(p, "before/after report")


def smooth_keywords(args: argparse.Namespace, mesh=None) -> dict:
    """``smooth_mesh``'s keywords from the parsed flags (the flags were built from the same
    option dataclasses: ``tests/cli`` checks that their defaults are the library's)."""
    from ...mesh.smoothing import RUN_KEYWORDS

    kw = {k: getattr(args, k) for k in RUN_KEYWORDS if hasattr(args, k)}
    if kw.get("regions") == "none":
        kw["regions"] = False
    kw["hold"] = None if mesh is None else _held_nodes(args, mesh)
    return kw


def run(args: argparse.Namespace) -> int:
    from ...io import write
    from .. import text as report

    check_metric_options(args)
    if args.parts is not None:
        _check_parts(args)
    if args.parts and all(str(x).lower().endswith(".pvtu") for x in (args.input, args.output)):
        return _smooth_pieces(args)
    _check_output(args)
    check_report(args.report, args.input, args.output)
    mesh = _in_precision(read_mesh(args.input), args.points_dtype)
    _check_output(args, mesh)
    if args.parts is not None:
        _check_parts(args, mesh.num_cells)
    compile_notice(args.quiet or args.json)
    progress = None if args.quiet else report.ProgressLine(args.method)
    smoothed, rep = _smoother(args)(
        mesh,
        method=args.method,
        **smooth_keywords(args, mesh),
        **_morph_options(args, mesh),
        progress=progress,
        return_info=True,
    )
    if progress is not None:
        progress.close()
    signals.check()
    write(args.output, smoothed, **encoding(args))
    metrics = metric_report(args, mesh, smoothed, target=rep.target)
    write_report(args.report, mesh, smoothed, rep, source=args.input, output=args.output,
                 metrics=metrics)  # fmt: skip
    if args.json:
        from ..records import dumps, smooth_record

        print(dumps(smooth_record(rep, args.output, metrics)))
    else:
        print(rep.table())
        if metrics is not None:
            print()
            print(report.metrics_change_text(metrics["before"], metrics["after"]))
        print(f"wrote {args.output}")
        if args.report:
            print(f"wrote {args.report}")
        if metrics is not None and metrics["requirements"]:
            print(report.requirements_text(metrics["requirements"], of=" of the smoothed mesh"))
    status = _still_invalid(rep.untangle)
    if status or metrics is None:
        return status
    return requirements_status(metrics["requirements"])


def _check_output(args: argparse.Namespace, mesh=None) -> None:
    check_output(args.input, args.output, mesh, file_format=args.output_format,
                 pieces=args.pieces)  # fmt: skip


def _morph_options(args: argparse.Namespace, mesh) -> dict:
    """``displace``/``steps`` of ``smooth_mesh`` from ``--displace``/``--steps``."""
    if args.displace is not None and args.displace not in mesh.point_data:
        known = ", ".join(sorted(mesh.point_data)) or "none"
        raise UserError(
            f"--displace {args.displace}: no such point-data array (the mesh has {known})"
        )
    if args.displace is None:
        if args.steps != 1:
            raise UserError("--steps goes with --displace (morphing increments)")
        return {}
    if args.steps < 1:
        raise UserError(f"--steps must be a whole number >= 1, got {args.steps}")
    if args.parts is not None:
        raise UserError("--displace runs in one process; it cannot go with --parts")
    return {"displace": args.displace, "steps": args.steps}


def _still_invalid(untangled) -> int:
    """0, or with cells left invalid by ``--allow-invalid`` a one-line warning and status 3."""
    if not untangled.invalid_after:
        return 0
    print(f"hepsmooth smooth: warning: {untangled.invalid_after} cells are still invalid after"
          " untangling (--allow-invalid: the best mesh found was written, not smoothed)",
          file=sys.stderr)  # fmt: skip
    return EXIT_STILL_INVALID


def _smooth_pieces(args: argparse.Namespace) -> int:
    """``.pvtu`` to ``.pvtu`` with ``--parts``: every worker reads and writes its own piece
    (``hepsmooth.dask.smooth_pvtu``); the whole mesh is never in one process."""
    from pathlib import Path

    from ...io.pvtu import piece_paths
    from .. import text as report

    _check_output(args)
    if args.report:
        raise UserError("--report draws the whole mesh; it cannot go with .pvtu pieces")
    for option in ("metric", "require"):
        if getattr(args, option) is not None:
            raise UserError(f"--{option} measures the whole mesh; it cannot go with .pvtu"
                            " pieces")  # fmt: skip
    pieces = len(piece_paths(Path(args.input)))
    if args.parts != pieces:
        raise UserError(
            f"{args.input} has {pieces} pieces: a .pvtu is smoothed in its own pieces "
            f"(--parts {pieces}), or read it into one file first"
        )
    hd, Client = _dask()
    progress = None if args.quiet else report.ProgressLine(args.method)
    kw = dict(method=args.method, **smooth_keywords(args), progress=progress)
    kw.pop("hold")  # a .pvtu's pieces take no --hold (their node ids are global)
    if args.scheduler:
        with Client(args.scheduler) as client:
            info = hd.smooth_pvtu(args.input, args.output, client, **kw)
    else:
        info = hd.smooth_pvtu(args.input, args.output, None, **kw)
    if progress is not None:
        progress.close()
    print(info.table())
    print(f"wrote {args.output} ({pieces} pieces, each written by its worker)")
    return 0


def _dask():
    """``(hepsmooth.dask, distributed.Client)``, or a clear error without the extra."""
    try:
        from distributed import Client

        import hepsmooth.dask as hd
    except ImportError as exc:
        raise UserError(
            f"--parts needs Dask ({exc.name} is missing): pip install 'hepsmooth[dask]'"
        ) from None
    return hd, Client


def _smoother(args: argparse.Namespace):
    """``smooth_mesh``, or with ``--parts K`` its partitioned form on Dask (``--scheduler``)."""
    from ...mesh.smoothing import smooth_mesh

    if args.parts is None:
        return smooth_mesh
    _check_parts(args)
    hd, Client = _dask()

    def partitioned(mesh, **kw):
        if args.scheduler:
            with Client(args.scheduler) as client:
                return hd.smooth_mesh(mesh, args.parts, client, **kw)
        return hd.smooth_mesh(mesh, args.parts, None, **kw)

    return partitioned


def _check_parts(args: argparse.Namespace, cells: int | None = None) -> None:
    """``--parts``: a whole number >= 1, at most the cells, a LocalCluster of a sane size,
    and only with the node policies the partitioned driver runs (no sliding)."""
    from ...mesh.options import NodePolicy

    if args.parts < 1:
        raise UserError(f"--parts must be a whole number >= 1, got {args.parts}")
    if cells is not None and args.parts > cells:
        raise UserError(f"--parts {args.parts}: the mesh has only {cells} cells")
    most = LOCAL_PARTS_PER_CORE * (os.cpu_count() or 1)
    if not args.scheduler and args.parts > most:
        raise UserError(
            f"--parts {args.parts} would start {args.parts} worker processes on this machine "
            f"(at most {most}, {LOCAL_PARTS_PER_CORE} per core); use --scheduler ADDRESS for a "
            "larger cluster"
        )
    policy = NodePolicy(boundary=args.boundary, interfaces=args.interfaces,
                        tagged=args.tagged, layers=args.layers)  # fmt: skip
    sliding = [f"--{name} slide" for name in policy.sliding()]
    if sliding:
        raise UserError(f"--parts cannot go with {', '.join(sliding)}: sliding nodes are not "
                        "partitioned; smooth without --parts")  # fmt: skip


def _in_precision(mesh, points_dtype: str | None):
    """``mesh`` with its points in ``--float32``/``--float64``'s type, so that smoothing
    computes in the precision that is written (None: as read)."""
    import numpy as np

    if points_dtype is None or mesh.points.dtype == np.dtype(points_dtype):
        return mesh
    return mesh.with_points(mesh.points.astype(points_dtype))


def _held_nodes(args: argparse.Namespace, mesh) -> np.ndarray | None:
    """The nodes ``--hold FILE`` and ``--hold-mask NAME`` name, as a mask (None: none)."""
    import numpy as np

    from ...mesh.foreign import as_mesh

    if args.hold is None and args.hold_mask is None:
        return None
    m, _ = as_mesh(mesh)
    mask = np.zeros(m.num_points, dtype=bool)
    if args.hold is not None:
        ids = _read_node_ids(args.hold)
        if ids.size and (ids.min() < 0 or ids.max() >= m.num_points):
            raise UserError(
                f"--hold {args.hold}: node ids must lie in 0..{m.num_points - 1}, "
                f"found {ids.min()}..{ids.max()}"
            )
        mask[ids] = True
    if args.hold_mask is not None:
        if args.hold_mask not in m.point_data:
            known = ", ".join(sorted(m.point_data)) or "none"
            raise UserError(
                f"--hold-mask {args.hold_mask}: no such point-data array (the mesh has {known})"
            )
        values = np.asarray(m.point_data[args.hold_mask])
        mask |= values.reshape(m.num_points, -1).any(axis=1) if values.size else False
    return mask


def _read_node_ids(path: str) -> np.ndarray:
    """Node ids from a ``.npy`` file or a text file (one id per line, ``#`` comments)."""
    import numpy as np

    try:
        if path.endswith(".npy"):
            ids = np.load(path, allow_pickle=False)
        else:
            ids = np.loadtxt(path, dtype=np.float64, comments="#", ndmin=1)
    except (OSError, ValueError) as e:
        raise UserError(f"--hold {path}: cannot read node ids ({e})") from None
    ids = np.asarray(ids).ravel()
    if ids.size and (not np.issubdtype(ids.dtype, np.number) or (ids != np.round(ids)).any()):
        raise UserError(f"--hold {path}: expected whole-number node ids, one per line or .npy")
    return ids.astype(np.int64)

"""``hepsmooth smooth IN OUT``: smooth a volume mesh and print the before/after table.

One process (``smooth_mesh``), or with ``--parts K`` the partitioned driver on Dask; a
``.pvtu`` to ``.pvtu`` with ``--parts`` is smoothed piece by piece by the workers.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING

from ...methods import DEFAULT_MESH_METHOD, DEFAULT_UNTANGLE, MESH_METHODS, METHODS, UNTANGLE_MODES
from .. import signals
from ..common import (
    EXIT_STILL_INVALID,
    UserError,
    check_output,
    check_report,
    compile_notice,
    encoding,
    read_mesh,
    write_report,
)
from ..options import encoding_options, io_arguments, json_option, method_option, report_option

if TYPE_CHECKING:  # numpy is imported where it is used: --help stays fast
    import numpy as np

NAME = "smooth"
HELP = "Smooth a volume mesh with GETMe (or the smart Laplacian) and print a quality table."

#: Most worker processes per core that ``--parts`` starts on this machine (no --scheduler).
LOCAL_PARTS_PER_CORE = 8


def add_arguments(p: argparse.ArgumentParser) -> None:
    io_arguments(p, "mesh (.vtu, .vtk, or any format meshio reads)")
    encoding_options(p)
    method_option(p, MESH_METHODS, DEFAULT_MESH_METHOD)
    sigma = METHODS[DEFAULT_MESH_METHOD].sigma
    p.add_argument(
        "--sigma", type=float, default=None, help=f"GETMe scaling factor σ (default {sigma:g})"
    )
    p.add_argument(
        "--relaxation", type=float, default=None, help="relaxation ρ in (0, 1] (default 1)"
    )
    p.add_argument(
        "--max-iter",
        type=int,
        default=None,
        help="iteration limit of the simultaneous (or Laplacian) phase (default 10 000);"
        " the sequential phase has --max-steps",
    )
    p.add_argument(
        "--tol",
        type=float,
        default=1e-4,
        help="stop when the mean quality improves less in one iteration (default 1e-4)",
    )
    p.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="step limit of the GETMe sequential phase (default 10⁶)",
    )
    p.add_argument(
        "--sequential-tol",
        type=float,
        default=None,
        help="GETMe sequential stops when its minimum rises less in 2000 steps (1e-3)",
    )
    p.add_argument("--parts", type=int, default=None,
                   help="split the mesh into this many parts smoothed on Dask workers (a"
                   " LocalCluster unless --scheduler; needs hepsmooth[dask])")  # fmt: skip
    p.add_argument("--scheduler", metavar="ADDRESS", help="--parts: a running Dask scheduler")
    node_options(p)
    p.add_argument(
        "--reorient",
        action="store_true",
        help="flip the node order of blocks whose every cell is inverted (left-handed)",
    )
    p.add_argument(
        "--untangle",
        choices=UNTANGLE_MODES,
        default=DEFAULT_UNTANGLE,
        help="auto: first move the free nodes of a start mesh with invalid cells until none is"
        " invalid, then smooth; off: refuse such a mesh (default auto)",
    )
    p.add_argument(
        "--allow-invalid",
        action="store_true",
        help="when untangling leaves invalid cells, write the best mesh found (not smoothed)"
        f" and exit with status {EXIT_STILL_INVALID} instead of refusing",
    )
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
    json_option(p)
    report_option(p, "before/after report")


def node_options(p: argparse.ArgumentParser) -> None:
    """``smooth``'s options for the nodes to hold or slide (docs/spec.md §4.3)."""
    p.add_argument(
        "--boundary",
        choices=("fixed", "slide", "free"),
        default="fixed",
        help="boundary nodes: held, sliding on the boundary surface, or free (default fixed)",
    )
    p.add_argument(
        "--feature-angle",
        type=float,
        default=30.0,
        help="degrees between face normals that make a feature edge when sliding (default 30)",
    )
    p.add_argument(
        "--regions",
        default=None,
        metavar="NAME",
        help="cell-data array of region ids; 'none' for one region (default: detect"
        " gmsh:physical, CellEntityIds, medit:ref, material, MaterialIds, gmsh:geometrical)",
    )
    p.add_argument(
        "--free-interfaces",
        action="store_true",
        help="let nodes between regions slide within their interface (default: held)",
    )
    p.add_argument(
        "--tagged",
        choices=("hold", "slide", "free"),
        default="hold",
        help="nodes of the file's surface, line and vertex cells (default hold)",
    )
    p.add_argument(
        "--layers",
        choices=("auto", "slide", "hold", "free"),
        default="auto",
        help="boundary layers (columns of thin wedges or hexahedra on the boundary): auto"
        " and slide: their nodes slide along their layer, keeping the layer heights and"
        " growth (in --parts: held); hold; free: smoothed like any cell (default auto)",
    )
    p.add_argument(
        "--fixed", metavar="FILE", help="node ids to hold: one per line, or a .npy file"
    )
    p.add_argument(
        "--fixed-mask", metavar="NAME", help="point-data array: non-zero nodes are held"
    )


def run(args: argparse.Namespace) -> int:
    from ...io import write
    from .. import text as report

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
        sigma=args.sigma,
        relaxation=args.relaxation,
        max_iter=args.max_iter,
        tol=args.tol,
        max_steps=args.max_steps,
        sequential_tol=args.sequential_tol,
        reorient=args.reorient,
        untangle=args.untangle,
        allow_invalid=args.allow_invalid,
        **_morph_options(args, mesh),
        fixed=_fixed_nodes(args, mesh),
        boundary=args.boundary,
        regions=False if args.regions == "none" else args.regions,
        interfaces="slide" if args.free_interfaces else "hold",
        tagged=args.tagged,
        feature_angle=args.feature_angle,
        layers=args.layers,
        progress=progress,
        return_info=True,
    )
    if progress is not None:
        progress.close()
    signals.check()
    write(args.output, smoothed, **encoding(args))
    write_report(args.report, mesh, smoothed, rep, source=args.input, output=args.output)
    if args.json:
        from ..records import dumps, smooth_record

        print(dumps(smooth_record(rep, args.output)))
    else:
        print(rep.table())
        print(f"wrote {args.output}")
        if args.report:
            print(f"wrote {args.report}")
    return _still_invalid(rep.untangle)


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
    pieces = len(piece_paths(Path(args.input)))
    if args.parts != pieces:
        raise UserError(
            f"{args.input} has {pieces} pieces: a .pvtu is smoothed in its own pieces "
            f"(--parts {pieces}), or read it into one file first"
        )
    hd, Client = _dask()
    progress = None if args.quiet else report.ProgressLine(args.method)
    kw = dict(method=args.method, sigma=args.sigma, relaxation=args.relaxation,
              max_iter=args.max_iter, tol=args.tol, max_steps=args.max_steps,
              sequential_tol=args.sequential_tol, reorient=args.reorient,
              boundary=args.boundary, interfaces="slide" if args.free_interfaces else "hold",
              regions=False if args.regions == "none" else args.regions, tagged=args.tagged,
              feature_angle=args.feature_angle, layers=args.layers,
              progress=progress)  # fmt: skip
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
    sliding = [flag for flag, on in (("--boundary slide", args.boundary == "slide"),
               ("--free-interfaces", args.free_interfaces),
               ("--tagged slide", args.tagged == "slide"),
               ("--layers slide", args.layers == "slide")) if on]  # fmt: skip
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


def _fixed_nodes(args: argparse.Namespace, mesh) -> np.ndarray | None:
    """The nodes ``--fixed FILE`` and ``--fixed-mask NAME`` name, as a mask (None: none)."""
    import numpy as np

    from ...mesh.foreign import as_mesh

    if args.fixed is None and args.fixed_mask is None:
        return None
    m, _ = as_mesh(mesh)
    mask = np.zeros(m.num_points, dtype=bool)
    if args.fixed is not None:
        ids = _read_node_ids(args.fixed)
        if ids.size and (ids.min() < 0 or ids.max() >= m.num_points):
            raise UserError(
                f"--fixed {args.fixed}: node ids must lie in 0..{m.num_points - 1}, "
                f"found {ids.min()}..{ids.max()}"
            )
        mask[ids] = True
    if args.fixed_mask is not None:
        if args.fixed_mask not in m.point_data:
            known = ", ".join(sorted(m.point_data)) or "none"
            raise UserError(
                f"--fixed-mask {args.fixed_mask}: no such point-data array (the mesh has {known})"
            )
        values = np.asarray(m.point_data[args.fixed_mask])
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
        raise UserError(f"--fixed {path}: cannot read node ids ({e})") from None
    ids = np.asarray(ids).ravel()
    if ids.size and (not np.issubdtype(ids.dtype, np.number) or (ids != np.round(ids)).any()):
        raise UserError(f"--fixed {path}: expected whole-number node ids, one per line or .npy")
    return ids.astype(np.int64)

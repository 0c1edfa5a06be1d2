"""Argument parsing and the sub-commands of ``hepsmooth``: a thin shell over the public API.

Argument parsing only imports the standard library; numpy/numba (and VTK) are
imported inside the sub-command that needs them, so ``hepsmooth --help`` is
instant. User errors (bad arguments, missing/corrupt/unsupported files,
invalid meshes: :class:`UserError`, the library's :class:`~hepsmooth.errors.InputError`
and its element checks, ``OSError``) print one line to stderr and exit with status 2;
any other exception is a bug: one line saying so, exit status 1 (``--debug`` or
``HEPSMOOTH_DEBUG=1``: with its traceback). Outputs are written atomically, so a failed
command never leaves a partial file.
"""

from __future__ import annotations

import argparse
import functools
import os
import re
import signal
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy is imported where it is used: --help stays fast
    import numpy as np

from ..methods import (
    DEFAULT_MESH_METHOD,
    DEFAULT_TRANSFORMATION,
    DEFAULT_UNTANGLE,
    MESH_METHODS,
    METHODS,
    PAPER_METHODS,
    TRANSFORMATIONS,
    UNTANGLE_MODES,
)
from . import signals

EXIT_USER_ERROR = 2
#: Any exception that is not an input error: a bug in hepsmooth.
EXIT_INTERNAL_ERROR = 1
#: ``smooth --allow-invalid`` wrote the best mesh untangling found, with cells still invalid.
EXIT_STILL_INVALID = 3


class UserError(Exception):
    """An error in the user's input: printed as one line, exit status 2."""


def _read_mesh(path: str, volume: bool = False):
    """The mesh in ``path``; with ``volume``, an error if it has no volume cells."""
    from ..elements.cells import is_volume
    from ..io import read
    from ..mesh.model import Mesh

    obj = read(path)
    if not isinstance(obj, Mesh):
        raise UserError(f"{path}: holds an element batch, not a mesh (use 'hepsmooth transform')")
    if volume and not any(is_volume(t) for t in obj.cell_types):
        has = ", ".join(obj.cell_types) or "no cells"
        raise UserError(f"{path}: has no volume cells (it has {has}); this needs a volume mesh")
    return obj


def _check_output(src: str | None, dst: str, mesh=None, args=None) -> None:
    """Fail before any work: unwritable output path, output = input, and with ``mesh`` a
    format that cannot store its cells (``args``: the ``--output-format`` option)."""
    import os

    from ..io import check_output

    pieces = getattr(args, "pieces", None)
    if pieces is not None and pieces < 1:  # write() checks it too, but after the smoothing
        raise UserError(f"--pieces must be a whole number >= 1, got {pieces}")
    check_output(dst, mesh, getattr(args, "output_format", None))
    if (
        src is not None
        and os.path.exists(dst)
        and os.path.exists(src)
        and os.path.samefile(src, dst)
    ):
        raise UserError(f"output {dst} is the input file; choose another output path")


# --- sub-commands -----------------------------------------------------------------


def _cmd_examples(args: argparse.Namespace) -> int:
    """Transform the paper's example heptahedra and print energy/quality before and after."""
    from . import text as report

    _compile_notice(False)
    print(report.paper_examples_table(args.file, args.method, args.sigma, args.orientation))
    return 0


def _cmd_smooth(args: argparse.Namespace) -> int:
    """Smooth a volume mesh with GETMe (or the smart Laplacian) and print a quality table."""
    from ..io import write
    from . import text as report

    if args.parts is not None:
        _check_parts(args)
    if args.parts and all(str(x).lower().endswith(".pvtu") for x in (args.input, args.output)):
        return _smooth_pieces(args)
    _check_output(args.input, args.output, None, args)
    _check_report(args, args.input, args.output)
    mesh = _in_precision(_read_mesh(args.input), args.points_dtype)
    _check_output(args.input, args.output, mesh, args)
    if args.parts is not None:
        _check_parts(args, mesh.num_cells)
    _compile_notice(args.quiet or args.json)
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
    write(args.output, smoothed, **_encoding(args))
    _write_report(args, mesh, smoothed, rep)
    if args.json:
        from .records import dumps, smooth_record

        print(dumps(smooth_record(rep, args.output)))
    else:
        print(rep.table())
        print(f"wrote {args.output}")
        if args.report:
            print(f"wrote {args.report}")
    return _still_invalid(rep.untangle)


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
    from ..io.pvtu import piece_paths
    from . import text as report

    _check_output(args.input, args.output, None, args)
    if args.report:
        raise UserError("--report draws the whole mesh; it cannot go with .pvtu pieces")
    from pathlib import Path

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
    from ..mesh.smoothing import smooth_mesh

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


#: Most worker processes per core that ``--parts`` starts on this machine (no --scheduler).
LOCAL_PARTS_PER_CORE = 8


def _check_parts(args: argparse.Namespace, cells: int | None = None) -> None:
    """``--parts``: a whole number >= 1, at most the cells, a LocalCluster of a sane size,
    and only with the node policies the partitioned driver runs (no sliding)."""
    import os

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


def _encoding(args: argparse.Namespace) -> dict:
    """``write``'s encoding arguments from ``--output-format``, ``--ascii/--binary`` and
    ``--float32/--float64`` (None: as the input file, else the format's default)."""
    return {
        "file_format": args.output_format,
        "binary": args.binary,
        "points_dtype": args.points_dtype,
        "pieces": args.pieces,
    }


def _fixed_nodes(args: argparse.Namespace, mesh) -> np.ndarray | None:
    """The nodes ``--fixed FILE`` and ``--fixed-mask NAME`` name, as a mask (None: none)."""
    import numpy as np

    from ..mesh.foreign import as_mesh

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


def _cmd_quality(args: argparse.Namespace) -> int:
    """Per cell type: count, invalid cells, normalized quality and energy, histogram."""
    from . import text as report

    if args.bins < 1:
        raise UserError(f"--bins must be a whole number >= 1, got {args.bins}")
    from .records import quality_data

    _check_report(args, args.file)
    mesh = _read_mesh(args.file, volume=True)
    _compile_notice(args.json)
    stage = _stage_printer("quality") if mesh.num_cells >= STAGE_CELLS and not args.json else None
    data = quality_data(mesh, bins=args.bins, conformity=not args.no_conformity, stage=stage)
    if args.json:
        from .records import dumps, quality_record

        print(dumps(quality_record(data, args.file)))
    else:
        print(report.quality_text(data))
    _write_report(args, mesh)
    if args.report and not args.json:
        print(f"wrote {args.report}")
    return 0


def _check_report(args: argparse.Namespace, *inputs: str) -> None:
    """Fail before any work when ``--report`` cannot be written: the ``[plot]`` extra is
    missing, its directory does not exist, or it is one of the command's files."""
    import os

    if not args.report:
        return
    from ..report import MissingExtraError
    from ..report.extras import require_plot

    try:
        require_plot("--report")
    except MissingExtraError as e:
        raise UserError(str(e)) from None
    directory = os.path.dirname(args.report) or "."
    if not os.path.isdir(directory):
        raise UserError(f"--report {args.report}: directory {directory} does not exist")
    for path in inputs:
        if os.path.abspath(path) == os.path.abspath(args.report):
            raise UserError(f"--report {args.report} is also the mesh file; choose another path")


def _write_report(args: argparse.Namespace, mesh, smoothed=None, info=None) -> None:
    """The HTML report of ``--report`` (the mesh alone, or before/after a smoothing run)."""
    if not args.report:
        return
    from ..report import write_report

    write_report(
        args.report,
        mesh,
        smoothed,
        info,
        source=getattr(args, "input", None) or getattr(args, "file", None),
        output=getattr(args, "output", None),
    )


def _cmd_render(args: argparse.Namespace) -> int:
    """Draw a mesh off screen into a PNG: cells coloured by normalised quality (or by an
    array of the file), invalid cells magenta, a colour bar; a clip shows the interior."""
    import os

    from ..report import MissingExtraError, render
    from ..report.extras import require
    from ..report.render import parse_clip, parse_size

    if not args.output.lower().endswith(".png"):
        raise UserError(f"output {args.output}: render writes PNG images; name it *.png")
    try:
        size = parse_size(args.size)
        clip = None if args.clip is None else parse_clip(args.clip)
    except ValueError as e:  # "size '12': ..." -> "--size '12': ..."
        raise UserError(f"--{e}") from None
    if args.worst is not None and args.worst < 1:
        raise UserError(f"--worst must be a whole number >= 1, got {args.worst}")
    directory = os.path.dirname(args.output) or "."
    if not os.path.isdir(directory):
        raise UserError(f"cannot write {args.output}: directory {directory} does not exist")
    try:
        require("pyvista", "hepsmooth render")
    except MissingExtraError as e:
        raise UserError(str(e)) from None
    mesh = _read_mesh(args.file, volume=True)
    _compile_notice(False)
    pic = render(mesh, args.output, scalars=args.scalars, clip=clip, worst=args.worst,
                 size=size, camera=args.camera, label=os.path.basename(args.file))  # fmt: skip
    what = "normalised quality" if pic.scalars == "quality" else repr(pic.scalars)
    text = f"wrote {args.output}: {pic.width}x{pic.height}, {pic.cells} cells by {what}"
    if pic.clip is not None:
        text += f", clipped at {pic.clip[0]} = {pic.clip[1]:.4g}"
    if pic.invalid:
        text += f", {pic.invalid} invalid (magenta)"
    print(text)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    """Points, cell blocks and data arrays of a mesh (or the shape of a batch)."""
    from ..io import read
    from . import text as report

    obj = read(args.file)
    if args.json:
        from .records import dumps, info_record

        print(dumps(info_record(obj, args.file)))
    else:
        print(report.info(obj, args.file))
    return 0


def _transform_steps(H, args: argparse.Namespace, sigma: float, history) -> object:
    """``--iterations`` steps of ``--method``: normalized as ``smooth`` normalizes (each
    element back to its centroid and mean edge length; docs/spec.md §3 step 2.2) unless
    ``--no-normalize``; with the raw steps, elements that grow past float range are the
    run's doing, and the error says so instead of blaming the input."""
    import numpy as np

    import hepsmooth as hs

    kw = dict(sigma=sigma, orientation=args.orientation)
    if args.normalize:  # tol 0: no element counts as regular, so every step is taken
        T, info = hs.smooth(H, args.method, max_iter=args.iterations, tol=0.0,
                            untangle="off", return_info=True, **kw)  # fmt: skip
        h = info.history
        for step in range(1, args.iterations + 1):
            history.add("transform", step, h.mean_ratio_mean[step], h.mean_ratio_min[step])
    else:
        T = H
        for step in range(1, args.iterations + 1):
            T = hs.transform(T, args.method, **kw)
            if not np.isfinite(T).all():
                raise UserError(
                    f"step {step} of {args.method!r} left coordinates beyond float range: the"
                    " raw steps grow the elements geometrically; drop --no-normalize"
                )
            q = hs.mean_ratio(T)
            history.add("transform", step, float(q.mean()), float(q.min()))
    if args.iterations:
        history.keep()  # every step's result replaces the last: the output is the last
    return T


def _cmd_transform(args: argparse.Namespace) -> int:
    """Apply an element transformation to a batch ``(N, n+1, 3)`` in .npy/.npz."""
    import numpy as np

    import hepsmooth as hs

    from ..io import read, write
    from ..mesh.results import MeshHistory

    _check_output(args.input, args.output)
    H = read(args.input)
    if not isinstance(H, np.ndarray):
        raise UserError(
            f"{args.input}: holds a mesh, not an element batch (use 'hepsmooth smooth')"
        )
    if args.iterations < 0:
        raise UserError(f"--iterations must be >= 0, got {args.iterations}")
    sigma = hs.methods.default_sigma(args.method) if args.sigma is None else args.sigma
    _check_report(args, args.input, args.output)
    _compile_notice(False)
    before = (hs.mean_ratio(H), hs.energy(H))
    history = MeshHistory()
    history.add("start", 0, float(before[0].mean()), float(before[0].min()))
    T = _transform_steps(H, args, sigma, history)
    write(args.output, T)
    if args.report:
        from ..report.html import write_batch_report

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


def _cmd_surface(args: argparse.Namespace) -> int:
    """Export the triangulated boundary surface of a mesh with trimesh."""
    from ..io.surface import write_surface
    from ..mesh.surface import conformity

    mesh = _read_mesh(args.file, volume=True)
    write_surface(args.output, mesh)
    c = conformity(mesh)
    print(
        f"wrote {args.output}: watertight {c.watertight}, enclosed volume {c.surface_volume:.6g} "
        f"vs cell volumes {c.cell_volume:.6g} (relative difference {c.relative_difference:.1e})"
    )
    return 0


def _cmd_generate(args: argparse.Namespace) -> int:
    """Generate a sample mesh: hexagonal prisms, split into heptahedra and pyramids or whole."""
    from ..io import write
    from ..mesh.generate import honeycomb, prism_honeycomb

    if args.kind == "dual" and len(args.paths) != 2:
        raise UserError("generate dual needs an input tet mesh and an output: IN OUT")
    if args.kind != "dual" and len(args.paths) != 1:
        raise UserError(f"generate {args.kind} needs one output path, got {len(args.paths)}")
    args.output = args.paths[-1]
    _check_output(args.paths[0] if args.kind == "dual" else None, args.output, None, args)
    if args.kind == "dual":
        mesh = _dual_of(args)
    else:
        make = prism_honeycomb if args.kind == "prisms" else honeycomb
        mesh = make(args.nx, args.ny, args.nz, args.distort, args.seed, args.edge, args.height)
    _check_output(None, args.output, mesh, args)
    write(args.output, mesh, **_encoding(args))
    print(f"wrote {args.output}: {mesh!r}")
    return 0


def _dual_of(args: argparse.Namespace):
    """The median dual of the tets of ``IN`` (their interior distorted first by
    ``--distort``, which keeps every tet valid)."""
    from ..mesh.dual import median_dual
    from ..mesh.generate import distort_interior, shortest_edges
    from ..mesh.model import CellBlock, Mesh

    source = _read_mesh(args.paths[0], volume=True)
    if "tetra" not in source.cell_types:
        raise UserError(f"{args.paths[0]}: generate dual needs tets; it has {source.cell_types}")
    tets = Mesh(source.points, [CellBlock("tetra", source.cells("tetra"))])
    if args.distort > 0:
        tets = distort_interior(tets, args.distort, seed=args.seed, edge=shortest_edges(tets))
    return median_dual(tets.points, tets.cells("tetra"))


def _cmd_methods(args: argparse.Namespace) -> int:
    """List the transformations and mesh smoothers: what each does, its equation, default σ."""
    width = max(len(m) for m in METHODS)
    for m in METHODS.values():
        sigma = "-" if m.sigma is None else f"{m.sigma:g}"
        print(f"{m.name:<{width}}  {m.kind:<14} σ {sigma:<4} {m.defined_in:<17} {m.title}")
    return 0


# --- parser ---------------------------------------------------------------------------


def _command(sub, name: str, func) -> argparse.ArgumentParser:
    """A sub-command whose help is ``func``'s docstring (RST backticks dropped)."""
    text = (func.__doc__ or "").replace("``", "")
    p = sub.add_parser(name, help=text, description=text)
    p.set_defaults(func=func, subparser=p)
    # Also after the command; SUPPRESS keeps ``hepsmooth --debug CMD`` from being reset.
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="on an internal error, show the traceback")  # fmt: skip
    return p


def _method_option(p: argparse.ArgumentParser, choices: tuple[str, ...], default: str) -> None:
    """``--method``, its choices and default from the method table."""
    p.add_argument(
        "--method",
        choices=choices,
        default=default,
        help=f"default: {default}; 'hepsmooth methods' lists what each does",
    )


def _orientation_option(p: argparse.ArgumentParser, default: str) -> None:
    """``--orientation`` of the paper's methods (docs/spec.md §1.1)."""
    p.add_argument(
        "--orientation",
        choices=("consistent", "paper"),
        default=default,
        help=f"face normals of the paper's methods: consistent, or paper's printed formulas "
        f"(default {default})",
    )


def _io_arguments(p: argparse.ArgumentParser, what: str) -> None:
    """The ``input`` and ``output`` positionals of a command that turns one file into another."""
    p.add_argument("input", help=f"input {what}")
    p.add_argument("output", help=f"output {what}; written atomically, never the input")


def _encoding_options(p: argparse.ArgumentParser) -> None:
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


def _add_smooth(sub) -> None:
    p = _command(sub, "smooth", _cmd_smooth)
    _io_arguments(p, "mesh (.vtu, .vtk, or any format meshio reads)")
    _encoding_options(p)
    _method_option(p, MESH_METHODS, DEFAULT_MESH_METHOD)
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
    _node_options(p)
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
    _json_option(p)
    _report_option(p, "before/after report")


def _report_option(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--report",
        metavar="REPORT.html",
        help=f"also write a self-contained HTML {what}: tables, histograms, renders"
        " (needs the [plot] extra)",
    )


def _add_render(sub) -> None:
    p = _command(sub, "render", _cmd_render)
    p.add_argument("file", help="volume mesh")
    p.add_argument("output", help="PNG image; written atomically")
    p.add_argument(
        "--clip",
        metavar="AXIS[=VALUE]",
        help="cut at x, y or z = VALUE (default: through the middle) and show the cells on"
        " the low side and those cut, whole",
    )
    p.add_argument(
        "--worst",
        type=int,
        metavar="K",
        help="only the K worst cells (invalid first), over a faint outline of the boundary",
    )
    p.add_argument(
        "--scalars",
        metavar="NAME",
        help="colour by this cell or point array of the file (default: normalised quality)",
    )
    p.add_argument("--size", default="800x600", metavar="WxH", help="pixels (default 800x600)")
    p.add_argument(
        "--camera",
        choices=("iso", "x", "y", "z"),
        default="iso",
        help="isometric, or looking along the x, y or z axis (default iso)",
    )


#: Meshes from this size on take over a second to measure: ``quality`` says what it does.
STAGE_CELLS = 100_000


def _stage_printer(command: str):
    """A ``stage(text)`` callback printing ``hepsmooth CMD: text...`` lines on stderr."""

    def stage(text: str) -> None:
        signals.check()
        print(f"hepsmooth {command}: {text}...", file=sys.stderr)
        sys.stderr.flush()

    return stage


def _compile_notice(quiet: bool) -> None:
    """From here to the command's end, one line on stderr when numba starts compiling a
    kernel: a cache miss (the first run: 22 s for the sample job on 2 cores; a mesh with a
    new cell-type mix: 17 s for an all-hex mesh after the sample), not a load from the
    cache (about a second). Whether a cache file exists says nothing about the mix at hand,
    so numba's own compile event decides."""
    _compile_listener().armed = not quiet


@functools.cache
def _compile_listener():
    """The one listener on numba's ``numba:compile`` event (fired only when a dispatcher
    compiles, never when it loads from its cache); it speaks once each time it is armed."""
    from numba.core import event

    class Notice(event.Listener):
        armed = False

        def on_start(self, event) -> None:
            signals.check()  # a safe point while numba compiles for a minute
            if self.armed:
                self.armed = False
                print("hepsmooth: compiling kernels for this mesh's cell types (first use"
                      " only, up to a minute; later runs load them from the cache)...",
                      file=sys.stderr)  # fmt: skip
                sys.stderr.flush()

        def on_end(self, event) -> None:
            signals.check()

    notice = Notice()
    event.register("numba:compile", notice)
    return notice


def _disarm_compile_notice() -> None:
    """No notice outside a command (without importing numba where no command armed it)."""
    if _compile_listener.cache_info().currsize:
        _compile_listener().armed = False


def _json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--json", action="store_true", help="print the report as JSON (the same numbers)"
    )


def _node_options(p) -> None:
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


def _add_transform(sub) -> None:
    p = _command(sub, "transform", _cmd_transform)
    _io_arguments(p, "batch (.npy / .npz)")
    _method_option(p, TRANSFORMATIONS, DEFAULT_TRANSFORMATION)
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
    _orientation_option(p, "consistent")
    _report_option(p, "report of the batch")


def _cmd_smooth_batch(args: argparse.Namespace) -> int:
    """Transform or smooth an element batch larger than memory (.npy / .zarr) on Dask."""
    from .batches import run_batch

    return run_batch(args, UserError)


def _add_smooth_batch(sub) -> None:
    p = _command(sub, "smooth-batch", _cmd_smooth_batch)
    p.add_argument("input", help="batch (N, k, 3): a .npy file or a .zarr store")
    p.add_argument("output", help="result: a .npy file or a .zarr store")
    _method_option(p, TRANSFORMATIONS, DEFAULT_TRANSFORMATION)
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


def _cmd_warmup(args: argparse.Namespace) -> int:
    """Compile every kernel into numba's cache now, so the first real job does not wait."""
    from ..mesh.warmup import warm_up

    def step(name: str, seconds: float) -> None:
        if not args.quiet:
            print(f"  {name:<28} {seconds:6.1f} s")

    seconds = warm_up(step)
    print(f"kernels compiled or loaded in {seconds:.1f} s; later runs load them from the cache")
    return 0


def _add_generate(sub) -> None:
    p = _command(sub, "generate", _cmd_generate)
    p.add_argument(
        "kind",
        choices=("honeycomb", "prisms", "dual"),
        help="honeycomb: hexagonal prisms split into heptahedra and pyramids; prisms: the"
        " same prisms whole (hexa_prism cells); dual: the median-dual polyhedral mesh of"
        " the tets of IN",
    )
    p.add_argument(
        "paths", nargs="+", metavar="[IN] OUT", help="output mesh (.vtu); dual: IN then OUT"
    )
    _encoding_options(p)
    p.add_argument("--nx", type=int, default=6, help="prisms along x (default 6)")
    p.add_argument("--ny", type=int, default=6, help="prisms along y (default 6)")
    p.add_argument("--nz", type=int, default=4, help="layers (default 4)")
    p.add_argument(
        "--distort", type=float, default=0.0, help="interior node noise / edge (default 0)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--edge", type=float, default=1.0, help="hexagon edge length (default 1)")
    p.add_argument(
        "--height",
        type=float,
        default=None,
        help="prism height (default: honeycomb 0.913 × edge, prisms 1 × edge)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hepsmooth",
        description="Regularize and smooth finite elements with GETMe (heptahedra and more).",
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show the traceback of an error (also HEPSMOOTH_DEBUG=1); without it an"
        " internal error is one line",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_smooth(sub)
    p = _command(sub, "quality", _cmd_quality)
    p.add_argument("file", help="mesh file")
    p.add_argument("--bins", type=int, default=10, help="histogram bins (default 10)")
    p.add_argument(
        "--no-conformity",
        action="store_true",
        help="skip the boundary-surface and volume check (the slow, memory-hungry part)",
    )
    _json_option(p)
    _report_option(p, "quality report")
    p = _command(sub, "info", _cmd_info)
    p.add_argument("file", help="mesh or batch file")
    _json_option(p)
    _add_transform(sub)
    _add_smooth_batch(sub)
    p = _command(sub, "surface", _cmd_surface)
    p.add_argument("file", help="volume mesh")
    p.add_argument("output", help="surface file (.stl, .ply, .obj, .glb, .off)")
    _add_generate(sub)
    _add_render(sub)
    _command(sub, "methods", _cmd_methods)
    p = _command(sub, "warmup", _cmd_warmup)
    p.add_argument("--quiet", action="store_true", help="print only the total")
    p = _command(sub, "examples", _cmd_examples)
    p.add_argument(
        "file",
        nargs="?",
        default=None,
        help="examples JSON (default: the paper's examples shipped with hepsmooth)",
    )
    _method_option(p, TRANSFORMATIONS, PAPER_METHODS[0])  # the paper's (1)
    p.add_argument("--sigma", type=float, default=0.1, help="scaling factor σ (default 0.1)")
    _orientation_option(p, "paper")
    return parser


def _one_line_warnings(command: str) -> None:
    """Show warnings as ``hepsmooth CMD: warning: ...`` lines (no source line, no class)."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = str(message).strip().splitlines()[0] if str(message).strip() else category.__name__
        print(f"hepsmooth {command}: warning: {text}", file=sys.stderr)

    warnings.showwarning = show


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        from .. import __version__

        print(__version__)
        return 0
    if args.command is None:
        parser.print_help()
        return EXIT_USER_ERROR
    restore_signals = signals.install()
    _one_line_warnings(args.command)
    try:
        code = args.func(args)
        signals.check()  # a signal whose exception C code swallowed, and that went on
        return code
    except BrokenPipeError:
        # The reader went away (``hepsmooth info x | head``): not an error. Point stdout
        # at devnull so that Python's exit flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        return signals.stopped(args.command, signal.SIGINT)
    except signals.Terminated:
        return signals.stopped(args.command, signal.SIGTERM)
    except Exception as exc:
        if signals.stopped_by is not None:  # the signal's exception was lost in a C callback
            return signals.stopped(args.command, signals.stopped_by)
        return _failed(args, exc)
    finally:
        _disarm_compile_notice()
        restore_signals()


def _debug(args: argparse.Namespace) -> bool:
    """``--debug`` (before or after the command) or ``HEPSMOOTH_DEBUG`` set and not 0."""
    env = os.environ.get("HEPSMOOTH_DEBUG", "")
    return bool(getattr(args, "debug", False)) or env not in ("", "0")


def _is_input_error(exc: BaseException) -> bool:
    """The CLI's own errors, the library's input errors and element checks (by where they
    were raised), and the operating system's file errors; everything else is a bug."""
    from ..errors import from_validation

    return isinstance(exc, (UserError, OSError)) or from_validation(exc)


def _failed(args: argparse.Namespace, exc: Exception) -> int:
    """Report ``exc`` in one line: an input error (status 2) or an internal one (status 1);
    with ``--debug`` its traceback first."""
    debug = _debug(args)
    if debug:
        import traceback

        traceback.print_exception(type(exc), exc, exc.__traceback__)
    text = str(exc).strip()
    message = text.splitlines()[0] if text else type(exc).__name__
    if _is_input_error(exc):
        if not isinstance(exc, UserError):  # the library names its keywords, not options
            message = as_typed(message, _options(args.subparser))
        print(f"hepsmooth {args.command}: error: {message}", file=sys.stderr)
        return EXIT_USER_ERROR
    how = "" if debug else "; rerun with --debug (or HEPSMOOTH_DEBUG=1) for the traceback"
    print(f"hepsmooth {args.command}: internal error (a bug in hepsmooth, please report it):"
          f" {type(exc).__name__}: {message}{how}", file=sys.stderr)  # fmt: skip
    return EXIT_INTERNAL_ERROR


def _options(p: argparse.ArgumentParser) -> dict[str, str]:
    """Keyword name -> option of the command's options named after their keyword
    (``max_iter`` -> ``--max-iter``; not ``binary`` -> ``--ascii``)."""
    out = {}
    for action in p._actions:  # argparse has no public list of a parser's options
        option = "--" + action.dest.replace("_", "-")
        if option in action.option_strings:
            out[action.dest] = option
    return out


_KEYWORD = re.compile(r"(?<![\w'\"-])[a-z]+(?:_[a-z]+)+(?![\w'\"(-])")
_LEADING = re.compile(r"^([a-z]+(?:_[a-z]+)*)(=|\s)")
_UNUSED = re.compile(r"(does not use )([a-z_]+(?:, [a-z_]+)*)")


def as_typed(message: str, options: dict[str, str]) -> str:
    """``message`` with the library's keyword names as the options the user typed: a name
    with an underscore wherever it stands (``max_iter`` -> ``--max-iter``), a plain one
    where it starts the message (``sigma must be``, ``regions='x' is``) or is listed as
    unused (``does not use sigma``); words that are no option of the command stay."""

    def typed(name: str) -> str:
        return options.get(name, name)

    message = _KEYWORD.sub(lambda m: typed(m[0]), message)
    message = _UNUSED.sub(lambda m: m[1] + ", ".join(map(typed, m[2].split(", "))), message)
    m = _LEADING.match(message)
    if m and m[1] in options:  # "regions='x' is" -> "--regions 'x' is"
        message = f"{options[m[1]]} {message[m.end() :]}"
    return message


if __name__ == "__main__":
    sys.exit(main())

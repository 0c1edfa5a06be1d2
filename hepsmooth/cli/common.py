"""What the sub-commands share at run time: the user-error type, exit statuses, reading
the input, checking the outputs before any work, the HTML report, stderr notices.

Only the standard library is imported here (numpy, numba and VTK inside the functions),
so that ``hepsmooth --help`` stays instant.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from . import signals

#: Bad arguments, missing/corrupt/unsupported files, invalid meshes.
EXIT_USER_ERROR = 2
#: Any exception that is not an input error: a bug in hepsmooth.
EXIT_INTERNAL_ERROR = 1
#: ``smooth --allow-invalid`` wrote the best mesh untangling found, with cells still invalid.
EXIT_STILL_INVALID = 3
#: ``--require``: a cell fails a requirement (the report and the output were written).
EXIT_REQUIREMENT_FAILED = 4

#: Meshes from this size on take over a second to measure: ``quality`` says what it does.
STAGE_CELLS = 100_000


class UserError(Exception):
    """An error in the user's input found by the command line's own checks: printed as
    one line, exit status 2. Its message names options as typed (``--bins``)."""


def read_mesh(path: str, volume: bool = False, polygons: bool = False):
    """The mesh in ``path``; with ``volume``, an error if it has no volume cells (with
    ``polygons`` also, unless it has polygons: a polygon run's mesh, docs/spec.md §4.12)."""
    from ..elements.cells import is_volume
    from ..io import read
    from ..mesh.model import Mesh
    from ..mesh.polygonal import is_polygon_block

    obj = read(path)
    if not isinstance(obj, Mesh):
        raise UserError(f"{path}: holds an element batch, not a mesh (use 'hepsmooth transform')")
    if volume and not any(is_volume(t) for t in obj.cell_types):
        if polygons and any(is_polygon_block(t) for t in obj.cell_types):
            return obj
        has = ", ".join(obj.cell_types) or "no cells"
        needs = "volume or polygon (triangle, quad, polygon)" if polygons else "volume"
        raise UserError(f"{path}: has no {needs} cells (it has {has}); this needs a {needs} mesh")
    return obj


def check_output(
    src: str | None,
    dst: str,
    mesh=None,
    *,
    file_format: str | None = None,
    pieces: int | None = None,
) -> None:
    """Fail before any work: a ``--pieces`` below 1, an unwritable output path, output =
    input, and with ``mesh`` a format that cannot store its cells (``file_format``: the
    ``--output-format`` option)."""
    from ..io import check_output as check_writable

    if pieces is not None and pieces < 1:  # write() checks it too, but after the smoothing
        raise UserError(f"--pieces must be a whole number >= 1, got {pieces}")
    check_writable(dst, mesh, file_format)
    if (
        src is not None
        and os.path.exists(dst)
        and os.path.exists(src)
        and os.path.samefile(src, dst)
    ):
        raise UserError(f"output {dst} is the input file; choose another output path")
    if src is not None and file_format in (None, "openfoam"):
        from ..io.registry import claimed_by

        if claimed_by(src, False) is not None and claimed_by(dst, True) is not None:
            from ..io.openfoam import same_polymesh

            if same_polymesh(src, dst):
                raise UserError(
                    f"output {dst} is the input's OpenFOAM case; choose another output path"
                )


def encoding(args) -> dict:
    """``write``'s encoding arguments from ``--output-format``, ``--ascii/--binary``,
    ``--float32/--float64`` and ``--pieces`` (None: as the input file, else the format's
    default)."""
    return {
        "file_format": args.output_format,
        "binary": args.binary,
        "points_dtype": args.points_dtype,
        "pieces": args.pieces,
    }


def check_report(report: str | None, *inputs: str) -> None:
    """Fail before any work when ``--report`` cannot be written: the ``[plot]`` extra is
    missing, its directory does not exist, or it is one of the command's files."""
    if not report:
        return
    from ..report import MissingExtraError
    from ..report.extras import require_plot

    try:
        require_plot("--report")
    except MissingExtraError as e:
        raise UserError(str(e)) from None
    directory = os.path.dirname(report) or "."
    if not os.path.isdir(directory):
        raise UserError(f"--report {report}: directory {directory} does not exist")
    for path in inputs:
        if os.path.abspath(path) == os.path.abspath(report):
            raise UserError(f"--report {report} is also the mesh file; choose another path")


def write_report(
    report: str | None, mesh, smoothed=None, info=None, *, source: str, output: str | None = None,
    summary: dict | None = None, metrics: dict | None = None,
) -> None:  # fmt: skip
    """The HTML report of ``--report`` (the mesh alone, or before/after a smoothing run;
    ``summary``: ``quality``'s numbers, for the energy and the volume check; ``metrics``:
    :func:`metric_report`'s numbers)."""
    if not report:
        return
    from ..report import write_report as write_html

    write_html(report, mesh, smoothed, info, source=source, output=output, summary=summary,
               metrics=metrics)  # fmt: skip


def check_metric_options(args) -> None:
    """Fail before any work on an unknown ``--metric`` name or an unreadable ``--require``."""
    if args.metric is None and args.require is None:
        return  # the metrics' kernels (numba) are imported only by a command that measures
    from ..errors import InputError
    from ..mesh.metrics import check_metrics, parse_requirements

    for option, value, check in (("--metric", args.metric, check_metrics),
                                 ("--require", args.require, parse_requirements)):  # fmt: skip
        if value is not None:
            try:
                check(value)
            except InputError as e:
                raise UserError(f"{option} {value}: {e}") from None


def metric_report(
    args, mesh, smoothed=None, bins: int | None = None, stage: Callable[[str], None] | None = None,
    target: str = "regular",
) -> dict | None:  # fmt: skip
    """The ``--metric``/``--require`` numbers of ``mesh`` (None without either option):
    :func:`hepsmooth.mesh.summary.metric_summary`, and with ``smoothed`` (a smoothing run)
    ``{"before": ..., "after": ..., "requirements": ...}``, the requirements checked on
    ``smoothed`` (``stage``: see :func:`stage_printer`). ``target``: the target kind the
    ``quality`` metric measures against, made from ``mesh`` (the run's, or ``quality
    --target``), the same targets for ``smoothed``."""
    if args.metric is None and args.require is None:
        return None
    from ..mesh.summary import metric_summary

    if stage is not None:
        stage("computing the metrics")
    names, require = args.metric or (), args.require or ()
    targets = None
    if target != "regular":
        from ..mesh.targets import cell_targets

        targets = cell_targets(mesh, target, getattr(args, "target_field", None))
    if smoothed is None:
        return metric_summary(mesh, names, bins=bins, requirements=require, target=targets)
    before = metric_summary(mesh, names, bins=bins, requirements=require, target=targets)
    after = metric_summary(smoothed, names, bins=bins, requirements=require, target=targets)
    return {"before": before["metrics"], "after": after["metrics"],
            "requirements": after["requirements"]}  # fmt: skip


def requirements_status(results: list[dict]) -> int:
    """0 when every requirement holds, else :data:`EXIT_REQUIREMENT_FAILED`."""
    return 0 if all(r["ok"] for r in results) else EXIT_REQUIREMENT_FAILED


def stage_printer(command: str, notes: dict[str, str] | None = None) -> Callable[[str], None]:
    """A ``stage(text)`` callback printing ``hepsmooth CMD: text...`` lines on stderr
    (``notes``: text added to a stage's line, such as how to skip it)."""
    notes = notes or {}

    def stage(text: str) -> None:
        signals.check()
        print(f"hepsmooth {command}: {text}{notes.get(text, '')}...", file=sys.stderr)
        sys.stderr.flush()

    return stage


class _CompileNotice:
    """The one ``numba:compile`` watch of a command (:func:`compile_notice`)."""

    armed = False
    stop: Callable[[], None] | None = None

    def on_start(self) -> None:
        signals.check()  # a safe point while numba compiles for a minute
        if self.armed:
            self.armed = False
            print("hepsmooth: compiling kernels for this mesh's cell types (first use"
                  " only, up to a minute; later runs load them from the cache)...",
                  file=sys.stderr)  # fmt: skip
            sys.stderr.flush()

    def on_end(self) -> None:
        signals.check()


_notice = _CompileNotice()


def compile_notice(quiet: bool) -> None:
    """From here to the command's end (:func:`end_compile_notice`), one line on stderr when
    numba starts compiling a kernel: a cache miss (the first run: 22 s for the sample job
    on 2 cores; a mesh with a new cell-type mix), not a load from the cache (about a
    second); see :func:`hepsmooth.mesh.warmup.watch_compiles`. With ``quiet`` no line,
    but the compile events stay safe points for a signal."""
    from ..mesh.warmup import watch_compiles

    if _notice.stop is None:
        _notice.stop = watch_compiles(_notice.on_start, _notice.on_end)
    _notice.armed = not quiet


def end_compile_notice() -> None:
    """Stop watching numba's compilations (the command ended)."""
    _notice.armed = False
    if _notice.stop is not None:
        stop, _notice.stop = _notice.stop, None
        stop()

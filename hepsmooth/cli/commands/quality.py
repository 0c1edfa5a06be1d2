"""``hepsmooth quality FILE``: the quality summary of a mesh, as tables or JSON; with
``--metric`` the solver metrics per cell type, with ``--require`` a gate on them (exit
status 4 when a cell fails a requirement)."""

from __future__ import annotations

import argparse

from ..common import (
    STAGE_CELLS,
    UserError,
    check_metric_options,
    check_report,
    compile_notice,
    metric_report,
    read_mesh,
    requirements_status,
    stage_printer,
    write_report,
)
from ..options import json_option, metric_options, report_option

NAME = "quality"
HELP = (
    "Per cell type: count, invalid cells, normalized quality and energy, histogram; with"
    " --metric solver metrics too, with --require a gate on them (exit status 4 when a cell"
    " fails one, 2 on bad input)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="mesh file")
    p.add_argument("--bins", type=int, default=10, help="histogram bins (default 10)")
    p.add_argument(
        "--no-conformity",
        action="store_true",
        help="skip the boundary-surface and volume check (the slow, memory-hungry part)",
    )
    from ...mesh.options import TARGETS

    p.add_argument("--target", choices=TARGETS, default="regular",
                   help="measure each cell against this target, made from the file itself"
                   " (see smooth --target; default regular)")  # fmt: skip
    p.add_argument("--target-field", metavar="NAME",
                   help="point- or cell-data array of --target field")  # fmt: skip
    metric_options(p, "the mesh")
    json_option(p)
    report_option(p, "quality report")


def run(args: argparse.Namespace) -> int:
    from ...mesh import summary
    from .. import text

    if args.bins < 1:
        raise UserError(f"--bins must be a whole number >= 1, got {args.bins}")
    check_metric_options(args)
    check_report(args.report, args.file)
    mesh = read_mesh(args.file, volume=True, polygons=True)
    compile_notice(args.json)
    stage = None
    if mesh.num_cells >= STAGE_CELLS and not args.json:
        skip = {summary.CONFORMITY_STAGE: " (--no-conformity skips this)"}
        stage = stage_printer("quality", skip)
    data = summary.quality_summary(mesh, bins=args.bins, conformity=not args.no_conformity,
                                   stage=stage, target=args.target,
                                   target_field=args.target_field)  # fmt: skip
    metrics = metric_report(args, mesh, bins=args.bins, stage=stage, target=data["target"])
    if metrics is not None:
        data.update(metrics)  # "metrics" and "requirements"
    if args.json:
        from ..records import dumps, quality_record

        print(dumps(quality_record(data, args.file)))
    else:
        print(text.quality_text(data))
        if metrics is not None:
            print()
            print(text.metrics_text(metrics))
    write_report(args.report, mesh, source=args.file, summary=data)
    if args.report and not args.json:
        print(f"wrote {args.report}")
    if metrics is None:
        return 0
    if metrics["requirements"] and not args.json:
        print()
        print(text.requirements_text(metrics["requirements"]))
    return requirements_status(metrics["requirements"])

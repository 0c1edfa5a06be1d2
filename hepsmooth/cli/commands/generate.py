"""``hepsmooth generate KIND [IN] OUT``: a sample mesh, or the median dual of a tet mesh."""

from __future__ import annotations

import argparse

from ..common import UserError, check_output, encoding, read_mesh
from ..options import encoding_options

NAME = "generate"
HELP = "Generate a sample mesh: hexagonal prisms, split into heptahedra and pyramids or whole."
#: ``--faces`` of ``generate dual``: ``median_dual``'s ``merge_faces`` / ``merge_boundary``.
DUAL_FACES = ("faceted", "merged", "merged-boundary")


def add_arguments(p: argparse.ArgumentParser) -> None:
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
    encoding_options(p)
    p.add_argument("--nx", type=int, default=6, help="prisms along x (default 6)")
    p.add_argument("--ny", type=int, default=6, help="prisms along y (default 6)")
    p.add_argument("--nz", type=int, default=4, help="layers (default 4)")
    p.add_argument(
        "--distort", type=float, default=0.0, help="interior node noise / edge (default 0)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--faces",
        choices=DUAL_FACES,
        default="faceted",
        help="dual: faceted (every planar piece a face; default), merged (one polygon per"
        " pair of neighbouring cells, as polyhedral converters make it) or merged-boundary"
        " (the boundary nodes' faces merged too)",
    )
    p.add_argument("--edge", type=float, default=1.0, help="hexagon edge length (default 1)")
    p.add_argument(
        "--height",
        type=float,
        default=None,
        help="prism height (default: honeycomb 0.913 × edge, prisms 1 × edge)",
    )


def run(args: argparse.Namespace) -> int:
    from ...io import write
    from ...mesh.generate import honeycomb, prism_honeycomb

    if args.kind == "dual" and len(args.paths) != 2:
        raise UserError("generate dual needs an input tet mesh and an output: IN OUT")
    if args.kind != "dual" and len(args.paths) != 1:
        raise UserError(f"generate {args.kind} needs one output path, got {len(args.paths)}")
    source = args.paths[0] if args.kind == "dual" else None
    output = args.paths[-1]
    kw = dict(file_format=args.output_format, pieces=args.pieces)
    check_output(source, output, None, **kw)
    if source is not None:
        mesh = _dual_of(source, args.distort, args.seed, args.faces)
    else:
        make = prism_honeycomb if args.kind == "prisms" else honeycomb
        mesh = make(args.nx, args.ny, args.nz, args.distort, args.seed, args.edge, args.height)
    check_output(None, output, mesh, **kw)
    write(output, mesh, **encoding(args))
    print(f"wrote {output}: {mesh!r}")
    return 0


def _dual_of(path: str, distort: float, seed: int, faces: str = "faceted"):
    """The median dual of the tets of ``path`` (their interior distorted first by
    ``--distort``, which keeps every tet valid), its faces as ``--faces`` says."""
    from ...mesh.dual import median_dual
    from ...mesh.generate import distort_interior, shortest_edges
    from ...mesh.model import CellBlock, Mesh

    source = read_mesh(path, volume=True)
    if "tetra" not in source.cell_types:
        raise UserError(f"{path}: generate dual needs tets; it has {source.cell_types}")
    tets = Mesh(source.points, [CellBlock("tetra", source.cells("tetra"))])
    if distort > 0:
        tets = distort_interior(tets, distort, seed=seed, edge=shortest_edges(tets))
    merge = {"merge_faces": faces != "faceted", "merge_boundary": faces == "merged-boundary"}
    try:
        return median_dual(tets.points, tets.cells("tetra"), **merge)
    except ValueError as exc:  # merged-boundary on a mesh whose boundary is not closed
        raise UserError(f"{path}: --faces {faces}: {exc}") from None

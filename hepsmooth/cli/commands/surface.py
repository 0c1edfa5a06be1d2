"""``hepsmooth surface FILE OUT``: the triangulated boundary surface of a volume mesh."""

from __future__ import annotations

import argparse

from ..common import read_mesh

NAME = "surface"
HELP = "Export the triangulated boundary surface of a mesh with trimesh."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="volume mesh")
    p.add_argument("output", help="surface file (.stl, .ply, .obj, .glb, .off)")


def run(args: argparse.Namespace) -> int:
    from ...io.surface import write_surface
    from ...mesh.surface import conformity

    mesh = read_mesh(args.file, volume=True)
    write_surface(args.output, mesh)
    c = conformity(mesh)
    print(
        f"wrote {args.output}: watertight {c.watertight}, enclosed volume {c.surface_volume:.6g} "
        f"vs cell volumes {c.cell_volume:.6g} (relative difference {c.relative_difference:.1e})"
    )
    return 0

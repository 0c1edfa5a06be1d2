"""``hepsmooth render FILE OUT.png``: an off-screen picture of a mesh by quality."""

from __future__ import annotations

import argparse
import os

from ..common import UserError, compile_notice, read_mesh

NAME = "render"
HELP = (
    "Draw a mesh off screen into a PNG: cells coloured by normalised quality (or by an"
    " array of the file), invalid cells magenta, a colour bar; a clip shows the interior."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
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


def run(args: argparse.Namespace) -> int:
    from ...report import MissingExtraError, render
    from ...report.extras import require
    from ...report.render import parse_clip, parse_size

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
    mesh = read_mesh(args.file, volume=True, polygons=True)
    compile_notice(False)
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

"""``hepsmooth info FILE``: what a mesh or batch file holds."""

from __future__ import annotations

import argparse

from ..options import json_option

NAME = "info"
HELP = "Points, cell blocks and data arrays of a mesh (or the shape of a batch)."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="mesh or batch file")
    json_option(p)


def run(args: argparse.Namespace) -> int:
    from ...io import read
    from .. import text

    obj = read(args.file)
    if args.json:
        from ..records import dumps, info_record

        print(dumps(info_record(obj, args.file)))
    else:
        print(text.info(obj, args.file))
    return 0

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

    obj = _zarr_batch(args.file) if args.file.rstrip("/").lower().endswith(".zarr") else None
    obj = read(args.file) if obj is None else obj
    if args.json:
        from ..records import dumps, info_record

        print(dumps(info_record(obj, args.file)))
    else:
        print(text.info(obj, args.file))
    return 0


def _zarr_batch(path: str):
    """A ``.zarr`` batch store (as ``smooth-batch`` writes), opened lazily: its shape and
    dtype are shown, nothing is loaded (needs the [dask] extra)."""
    from ..common import UserError

    try:
        from ...dask.batches import open_batch
    except ImportError as exc:
        raise UserError(
            f"{path}: reading a .zarr batch needs Dask ({exc.name} is missing): "
            "pip install 'hepsmooth[dask]'"
        ) from None
    return open_batch(path)

"""A mesh's quality summary: what ``hepsmooth quality`` prints, as plain numbers.

Per cell type the statistics of :meth:`~hepsmooth.mesh.results.CellQuality.stats` and a
histogram of the normalized quality, the left-handed blocks, the types not measured,
the degenerate (collapsed) cells and the boundary conformity check, in one dict of
Python and NumPy values (``hepsmooth quality --json`` prints it with the file's name).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import InputError
from .collapsed import degenerate_cells, describe_degenerate
from .options import check_kind
from .quality import cell_quality, left_handed_blocks
from .surface import conformity as check_conformity
from .targets import cell_targets

#: The ``stage`` text of the conformity check (the command line adds how to skip it).
CONFORMITY_STAGE = "checking the boundary surface and volumes"


def histogram_counts(values: np.ndarray, bins: int) -> dict[str, list]:
    """``{"edges": [...], "counts": [...]}``: ``bins`` equal bins over ``[0, 1]`` of
    ``values`` clipped to that range (edges rounded to 12 digits: 0.3, not
    0.30000000000000004)."""
    counts, edges = np.histogram(np.clip(values, 0.0, 1.0), bins=bins, range=(0.0, 1.0))
    return {"edges": np.round(edges, 12).tolist(), "counts": counts.tolist()}


def quality_summary(
    mesh: Any,
    bins: int = 10,
    conformity: bool = True,
    stage: Callable[[str], None] | None = None,
    target: str = "regular",
    target_field: str | None = None,
) -> dict[str, Any]:
    """The quality summary of the :class:`~hepsmooth.mesh.model.Mesh` ``mesh``: what
    ``hepsmooth quality`` reports.

    Returns a dict with

    * ``"types"``: per measured cell type the fields of
      :class:`~hepsmooth.mesh.results.TypeStats` and ``"histogram"`` (see
      :func:`histogram_counts`, ``bins`` bins of the normalized quality);
    * ``"left_handed_blocks"``: ``{"block", "type", "cells"}`` of each block whose every
      cell is inverted (``smooth_mesh(reorient=True)`` flips them);
    * ``"not_measured"``: the sorted names of the cell types passed through;
    * ``"degenerate"``: ``None``, or ``{"count", "cells", "text"}`` of the collapsed cells;
    * ``"conformity"``: ``None`` with ``conformity=False`` (the slow, memory-hungry part),
      else the fields of :func:`~hepsmooth.mesh.surface.conformity`'s result with
      ``"relative_difference"`` and ``"conforming"``.

    * ``"target"``: what the quality is measured against (``target``/``target_field`` as in
      :func:`~hepsmooth.mesh.quality.cell_quality`, made from ``mesh`` itself).

    ``stage(text)``, if given, is called as each phase starts (the command line prints it
    for large meshes).
    """
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 1:
        raise InputError(f"bins must be a whole number >= 1, got {bins!r}")
    if stage is not None:
        stage(f"measuring {mesh.num_cells} cells")
    kind = check_kind(target, target_field)
    targets = None if kind == "regular" else cell_targets(mesh, kind, target_field)
    per_type = cell_quality(mesh, target=targets)
    suspects = [  # only blocks of a type with invalid cells can be left-handed
        i
        for i, b in enumerate(mesh.blocks)
        if b.type in per_type and not per_type[b.type].valid.all()
    ]
    data: dict[str, Any] = {
        "types": {
            name: {
                **dataclasses.asdict(cq.stats()),
                "histogram": histogram_counts(cq.quality, bins),
            }
            for name, cq in per_type.items()
        },
        "left_handed_blocks": [
            {"block": i, "type": mesh.blocks[i].type, "cells": len(mesh.blocks[i])}
            for i in left_handed_blocks(mesh, suspects)
        ],
        "not_measured": sorted({b.type for b in mesh.blocks if b.type not in per_type}),
        "degenerate": None,
        "conformity": None,
        "target": "regular" if targets is None else targets.kind,
    }
    degenerate = degenerate_cells(mesh)
    if len(degenerate):  # collapsed cells that are no cell type: invalid, but not tangled
        data["degenerate"] = {"count": len(degenerate), "cells": degenerate,
                              "text": describe_degenerate(mesh, degenerate)}  # fmt: skip
    if conformity:
        if stage is not None:
            stage(CONFORMITY_STAGE)
        c = check_conformity(mesh)
        data["conformity"] = {
            **dataclasses.asdict(c),
            "relative_difference": c.relative_difference,
            "conforming": c.ok(),
        }
    return data

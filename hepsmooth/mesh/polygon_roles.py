"""Which nodes of a polygon run are held and which slide (docs/spec.md §4.12), in the
vocabulary of :func:`~hepsmooth.mesh.constraints.node_roles`: the rim is the boundary, the
edges between polygons of different regions the interfaces, the file's line cells tagged
curves (:mod:`hepsmooth.mesh.polygonal` says what moves where)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .constraints import (
    REASONS,
    REGION_ARRAYS,
    NodeRoles,
    _mask,
    region_array,
    tagged_cells,
    user_mask,
)
from .model import Mesh
from .polygonal import PolygonCells, rim_edges
from .topology import unique_rows_count


def _cell_values(mesh: Mesh, cells: PolygonCells, name: str) -> np.ndarray:
    """The first component of cell-data ``name`` on each polygon, as float64."""
    parts = [np.asarray(a, dtype=np.float64).reshape(len(b), -1)[:, 0]
             for a, b in zip(mesh.cell_data[name], mesh.blocks, strict=True)]  # fmt: skip
    return np.concatenate(parts)[cells.global_ids]


def region_borders(mesh: Mesh, cells: PolygonCells, name: str) -> np.ndarray:
    """Edges ``(B, 2)`` shared by two polygons of different values of cell-data ``name``."""
    value = _cell_values(mesh, cells, name)
    e = np.sort(cells.edges(), axis=1)
    owner = np.repeat(value, cells.sizes)
    rows, inverse, _ = unique_rows_count(e)
    lo = np.full(len(rows), np.inf)
    hi = np.full(len(rows), -np.inf)
    np.minimum.at(lo, inverse, owner)
    np.maximum.at(hi, inverse, owner)
    return rows[lo != hi]


def _by_size(values: np.ndarray, cells: PolygonCells) -> list[np.ndarray]:
    """``values (M, ...)`` per polygon split as ``cells.by_size()`` groups them (the Slider
    compares the reference normals, not the polygons' own, in its feature test)."""
    return np.split(values, np.cumsum([len(f) for f in cells.by_size().values()])[:-1])


def polygon_regions(mesh: Mesh, cells: PolygonCells, regions: Any) -> str | None:
    """The cell-data array whose values split the polygons into regions, or None: the
    caller's name, ``False`` for none, by default the first region array (``REGION_ARRAYS``)
    with more than one value over the polygons."""
    if regions is False:
        return None
    if regions is not None:
        return region_array(mesh, regions)
    for name in REGION_ARRAYS:
        if name in mesh.cell_data:
            if len(np.unique(_cell_values(mesh, cells, name))) > 1:
                return name
    return None


def polygon_roles(
    mesh: Mesh,
    cells: PolygonCells,
    *,
    fixed: Any = None,
    boundary: str = "hold",
    regions: Any = None,
    interfaces: str = "hold",
    tagged: str = "hold",
    feature_angle: float = 30.0,
    surface: str = "smooth",
    **_: Any,
) -> NodeRoles:
    """Held and sliding nodes of a polygon run (module docstring). On a
    surface a ``free`` rim slides along itself as ``slide`` does: the Slider keeps every
    open edge as a curve (a rim node that left the surface's rim would shrink it)."""
    from .sliding import AUTO_SURFACE, Slider

    surface = AUTO_SURFACE["polygons"] if surface == "auto" else surface

    P = mesh.num_points
    masks = {reason: _mask(P, []) for reason in REASONS}
    masks["user"] = user_mask(P, fixed)
    # Nodes of no polygon (a surface_only run's inner volume nodes) belong to cells this
    # run does not evaluate: held, as "unsupported".
    masks["unsupported"] = np.ones(P, dtype=bool)
    masks["unsupported"][cells.nodes] = False
    surfaces = [] if cells.plane is not None else list(cells.by_size().values())
    curves = [np.zeros((0, 2), dtype=np.int64)]
    rim = rim_edges(cells)
    if boundary == "hold":
        masks["boundary"] = _mask(P, rim.ravel())
    elif boundary == "slide" and cells.plane is not None:
        curves.append(rim)  # on a surface the Slider finds the rims itself
    name = polygon_regions(mesh, cells, regions)
    if name is not None:
        borders = region_borders(mesh, cells, name)
        if interfaces == "hold":
            masks["interface"] = _mask(P, borders.ravel())
        elif interfaces == "slide":
            curves.append(borders)
    tag = tagged_cells(mesh)
    masks["tagged"] = _mask(P, tag.points if tagged != "free" else [])
    if tagged == "hold":
        masks["tagged"] |= _mask(P, tag.lines.ravel())
    elif tagged == "slide":
        curves.append(tag.lines)
    curves_all = np.concatenate(curves).astype(np.int64)
    slider = None
    if surfaces or len(curves_all):
        held = np.logical_or.reduce(list(masks.values()))
        normals = _by_size(cells.normals, cells) if surfaces else None
        slider = Slider(mesh.points, surfaces, curves_all, feature_angle, held, surface, normals)
        masks["corner"] = _mask(P, slider.corners)
        if not len(slider.nodes):
            slider = None
    fixed_mask = np.zeros(P, dtype=bool)
    counts = {}
    for reason in REASONS:
        counts[reason] = int((masks[reason] & ~fixed_mask).sum())
        fixed_mask |= masks[reason]
    return NodeRoles(fixed_mask, slider, name, counts, None)


__all__ = ["polygon_roles"]

"""Which nodes smoothing holds, which slide, and why (docs/spec.md §4.3).

A node is *held* (never written) for one of these reasons, counted in this order:
``user`` (the caller's ``fixed``), ``unsupported`` (a node of a cell hepsmooth cannot
evaluate), ``boundary``, ``interface`` (shared by cells of different regions),
``tagged`` (a node of a 0D-2D cell of the file), ``layer`` (a node of a boundary layer,
:mod:`~hepsmooth.mesh.layers`, with ``layers="hold"``), ``corner`` (a feature corner of a
sliding surface). A *sliding* node moves like a free node and is put back onto its constraint
after every step (:class:`~hepsmooth.mesh.sliding.Slider`).

Regions are the values of one cell-data array over the volume cells: named by the
caller, or the first of :data:`REGION_ARRAYS` that has more than one value there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..elements.cells import is_volume
from ..errors import InputError, InputTypeError
from .model import Mesh
from .topology import singleton_rows, unique_rows_count

#: Cell-data arrays that name regions, by convention of the formats that write them, in
#: the order they are tried: gmsh's physical groups, VTK/Exodus/meshio's entity ids,
#: medit's references, common material arrays, then gmsh's geometric entities (one per
#: CAD volume: they separate volumes when no physical group does).
REGION_ARRAYS = (
    "gmsh:physical",
    "CellEntityIds",
    "medit:ref",
    "material",
    "MaterialIds",
    "gmsh:geometrical",
)

#: Cell types that tag surfaces, curves and points (first-order ones slide on).
_SURFACE_TYPES = ("triangle", "quad", "polygon")
_LOWER_PREFIXES = ("vertex", "line", "triangle", "quad", "polygon", "pixel")
#: Reasons a node is held, in the order they are counted.
REASONS = ("user", "unsupported", "boundary", "interface", "tagged", "layer", "corner")


def is_lower_dimensional(name: str) -> bool:
    """True for 0D-2D cell types (``vertex``, ``line*``, ``triangle*``, ``quad*``, ...)."""
    return name.startswith(_LOWER_PREFIXES)


def region_array(mesh: Mesh, regions: Any) -> str | None:
    """The cell-data array whose values are the regions, or None (one region).

    ``regions``: ``None`` to detect (:data:`REGION_ARRAYS`), a name, or ``False``.
    """
    if regions is False:
        return None
    if regions is not None:
        if not isinstance(regions, str) or regions not in mesh.cell_data:
            known = ", ".join(sorted(mesh.cell_data)) or "none"
            raise InputError(f"regions={regions!r} is not a cell-data array; the mesh has {known}")
        return regions
    for name in REGION_ARRAYS:
        if name in mesh.cell_data and len(np.unique(_volume_values(mesh, name))) > 1:
            return name
    return None


def _volume_values(mesh: Mesh, name: str) -> np.ndarray:
    parts = [
        np.asarray(a).reshape(len(b), -1)[:, 0]
        for a, b in zip(mesh.cell_data[name], mesh.blocks, strict=True)
        if is_volume(b.type)
    ]
    return np.concatenate(parts) if parts else np.zeros(0)


def cell_regions(mesh: Mesh, name: str) -> np.ndarray:
    """Region value per global cell (``float64``; NaN for cells that are not volume cells)."""
    parts = []
    for a, b in zip(mesh.cell_data[name], mesh.blocks, strict=True):
        values = np.asarray(a, dtype=np.float64).reshape(len(b), -1)[:, 0]
        parts.append(values if is_volume(b.type) else np.full(len(b), np.nan))
    return np.concatenate(parts) if parts else np.zeros(0)


def interface_faces(mesh: Mesh, region: np.ndarray, faces: dict | None = None) -> dict:
    """Faces shared by two volume cells of different regions: ``{s: (F_s, s)}`` node cycles
    (oriented out of one of the two cells; ``faces``: ``mesh.faces()`` if already made)."""
    out = {}
    for s, (nodes, cell) in (mesh.faces() if faces is None else faces).items():
        key = np.sort(nodes, axis=1)
        order = np.lexsort(key.T[::-1])
        key, nodes, cell = key[order], nodes[order], cell[order]
        same = (key[1:] == key[:-1]).all(axis=1)  # face i and i + 1 are one face
        pairs = np.flatnonzero(same)
        differ = region[cell[pairs]] != region[cell[pairs + 1]]
        out[s] = nodes[pairs[differ]]
    return out


#: Cell-data arrays whose values tell one tagged entity from another (their borders are
#: kept when the entity slides), tried in this order.
TAG_ARRAYS = ("gmsh:physical", "gmsh:geometrical", "CellEntityIds", "medit:ref")


@dataclass
class Tagged:
    """The file's lower-dimensional cells (:func:`tagged_cells`)."""

    polygons: list[np.ndarray]  # first-order triangles, quads, polygons: (F, s) each
    tags: list[np.ndarray]  # an entity id per polygon row (block and tag value)
    lines: np.ndarray  # (L, 2) line cells
    points: np.ndarray  # nodes of vertex and higher-order 0D-2D cells


def tagged_cells(mesh: Mesh) -> Tagged:
    """The file's 0D-2D cells: surfaces, curves and the nodes that can only be held."""
    polygons, tags, lines, points = [], [], [], [np.zeros(0, dtype=np.int64)]
    tag_array = next((n for n in TAG_ARRAYS if n in mesh.cell_data), None)
    for i, b in enumerate(mesh.blocks):
        if not is_lower_dimensional(b.type) or not len(b):
            continue
        if b.type in _SURFACE_TYPES:
            polygons.append(b.cells)
            value = (
                np.asarray(mesh.cell_data[tag_array][i]).reshape(len(b), -1)[:, 0]
                if tag_array
                else np.zeros(len(b))
            )
            tags.append(np.full(len(b), i * 1e9) + np.asarray(value, dtype=np.float64))
        elif b.type == "line":
            lines.append(b.cells)
        else:
            points.append(b.cells.ravel())
    line_array = np.concatenate(lines) if lines else np.zeros((0, 2), dtype=np.int64)
    return Tagged(polygons, tags, line_array, np.unique(np.concatenate(points)))


def _face_keys(faces: list[np.ndarray]) -> set:
    """Hashable keys of faces by their sorted nodes."""
    return {tuple(r) for f in faces for r in np.sort(f, axis=1).tolist()}


def tag_borders(polygons: list[np.ndarray], tags: list[np.ndarray]) -> np.ndarray:
    """Edges ``(K, 2)`` where tagged polygons of different entities meet, or where only one
    tagged polygon has the edge (the entity's rim)."""
    if not polygons:
        return np.zeros((0, 2), dtype=np.int64)
    edges, etag = [], []
    for f, t in zip(polygons, tags, strict=True):
        e = np.stack([f, np.roll(f, -1, axis=1)], axis=-1).reshape(-1, 2)
        edges.append(np.sort(e, axis=1))
        etag.append(np.repeat(t, f.shape[1]))
    e, t = np.concatenate(edges), np.concatenate(etag)
    rows, inverse, counts = unique_rows_count(e)
    tmin = np.full(len(rows), np.inf)
    tmax = np.full(len(rows), -np.inf)
    np.minimum.at(tmin, inverse, t)
    np.maximum.at(tmax, inverse, t)
    return rows[(counts == 1) | (tmin != tmax)]


@dataclass
class NodeRoles:
    """The held nodes (``fixed (P,)``), how many were held for each reason (``counts``; a
    node counts for its first reason), the sliding constraint (None: nothing slides) and
    the region array used."""

    fixed: np.ndarray
    slider: Any = None
    region_array: str | None = None
    counts: dict[str, int] = field(default_factory=dict)
    layers: Any = None  # the boundary layers kept (``Layers``), None when not looked for


def _mask(P: int, ids: np.ndarray) -> np.ndarray:
    m = np.zeros(P, dtype=bool)
    m[np.asarray(ids, dtype=np.int64)] = True
    return m


def user_mask(P: int, fixed: Any) -> np.ndarray:
    """The caller's held nodes (``smooth_mesh(hold=...)``: node indices or a boolean mask
    ``(P,)``) as a mask."""
    mask = np.zeros(P, dtype=bool)
    if fixed is None:
        return mask
    f = np.asarray(fixed)
    if f.dtype == bool:
        if f.shape != (P,):
            raise InputError(f"a boolean hold= mask must have shape ({P},), got {f.shape}")
        return f.copy()
    if f.size and not np.issubdtype(f.dtype, np.integer):
        raise InputTypeError(f"hold= must be node indices or a boolean mask, got {f.dtype}")
    f = f.astype(np.int64).ravel()
    if f.size and (f.min() < 0 or f.max() >= P):
        raise InputError(f"hold= node indices must lie in 0..{P - 1}")
    mask[f] = True
    return mask


def _faces_list(faces: dict[int, np.ndarray]) -> list[np.ndarray]:
    return [f for f in faces.values() if len(f)]


def single_faces(all_faces: dict) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """The faces of one volume cell only, ``{s: (outward nodes (F_s, s), cell (F_s,))}``, in
    the order of :meth:`Mesh.boundary_faces` (``all_faces``: :meth:`Mesh.faces`)."""
    out = {}
    for s, (nodes, cell) in all_faces.items():
        rows = singleton_rows(np.sort(nodes, axis=1))
        out[s] = (nodes[rows], cell[rows])
    return out


def node_roles(
    mesh: Mesh,
    *,
    fixed: Any = None,
    boundary: str = "hold",
    regions: Any = None,
    interfaces: str = "hold",
    tagged: str = "hold",
    feature_angle: float = 30.0,
    surface: str = "smooth",
    layers: str = "free",
    measured: np.ndarray | None = None,
    elsewhere: dict | None = None,
    broken: np.ndarray | None = None,
) -> NodeRoles:
    """Held and sliding nodes of a smoothing run (module docstring; modes validated).

    ``measured``: the global ids of the cells the kernels evaluate (``MeshArrays.global_ids``);
    the nodes of every other volume cell are held as ``unsupported``. None: work them out.
    ``elsewhere``: for a piece of a larger mesh, which of its :func:`single_faces` another
    piece has too, ``{s: (shared (F_s,) bool, region on the other side (F_s,))}``: those are
    no boundary, and an interface where the other side's region differs. ``layers``:
    ``"slide"`` (the nodes of boundary layers slide on their layer surfaces), ``"hold"``
    or ``"free"`` (not looked for); ``broken (C,)``: cells whose layer columns are not kept.
    ``surface``: the sliding surface, ``"smooth"`` or ``"faceted"`` (:mod:`.sliding`;
    ``"auto"``: smooth).
    """
    from .sliding import AUTO_SURFACE, Slider

    surface = AUTO_SURFACE["volume"] if surface == "auto" else surface
    P = mesh.num_points
    masks: dict[str, np.ndarray] = {"user": user_mask(P, fixed)}
    masks["unsupported"] = _mask(P, _unsupported_nodes(mesh, measured))
    surfaces: list[np.ndarray] = []  # polygons the sliding nodes stay on
    all_faces = mesh.faces()  # once: the boundary and the interfaces both need them
    single = single_faces(all_faces)
    inner = {s: np.zeros(len(n), dtype=bool) for s, (n, _) in single.items()}
    if elsewhere is not None:
        inner = {s: np.asarray(elsewhere[s][0], dtype=bool) for s in single}
    bfaces = {s: n[~inner[s]] for s, (n, _) in single.items()}
    bnodes = _nodes_of(_faces_list(bfaces))
    masks["boundary"] = _mask(P, bnodes) if boundary == "hold" else _mask(P, [])
    if boundary == "slide":
        surfaces += _faces_list(bfaces)
    name = region_array(mesh, regions)
    masks["interface"] = _mask(P, [])
    if name is not None:
        region = cell_regions(mesh, name)
        ifaces = _faces_list(interface_faces(mesh, region, all_faces))
        if elsewhere is not None:  # faces shared with other pieces across a region change
            ifaces += [n[inner[s] & (np.asarray(elsewhere[s][1]) != region[c])]
                       for s, (n, c) in single.items()]  # fmt: skip
            ifaces = [f for f in ifaces if len(f)]
        if interfaces == "hold":
            masks["interface"] = _mask(P, _nodes_of(ifaces))
        else:
            surfaces += ifaces
    found = None
    masks["layer"] = _mask(P, [])
    if layers != "free":
        from .layers import find_layers

        found = find_layers(mesh, _faces_list(bfaces), broken)
        if layers == "hold":
            masks["layer"] = _mask(P, found.nodes)
        else:
            surfaces += found.surfaces
    tag = tagged_cells(mesh)
    sliding_keys = _face_keys(surfaces)  # boundary and interfaces that slide
    on = [
        np.array([tuple(r) in sliding_keys for r in np.sort(f, axis=1).tolist()], dtype=bool)
        for f in tag.polygons
    ]
    # Tagged faces on a sliding surface slide with it, their entities' borders kept as
    # feature curves; the other tagged cells follow ``tagged``.
    curves = tag_borders([f[m] for f, m in zip(tag.polygons, on, strict=True)],
                         [t[m] for t, m in zip(tag.tags, on, strict=True)])  # fmt: skip
    surface_nodes = _nodes_of(surfaces)
    line_on = np.isin(tag.lines, surface_nodes).all(axis=1)
    curves = np.concatenate([curves, tag.lines[line_on]])
    rest = [f[~m] for f, m in zip(tag.polygons, on, strict=True)]
    rest_lines = tag.lines[~line_on]
    masks["tagged"] = _mask(P, tag.points if tagged != "free" else [])
    if tagged == "hold":
        rest_nodes = np.concatenate([_nodes_of(rest), rest_lines.ravel()])
        masks["tagged"] |= _mask(P, rest_nodes)
    elif tagged == "slide":
        surfaces += [f for f in rest if len(f)]
        curves = np.concatenate([curves, rest_lines])
    slider = None
    masks["corner"] = _mask(P, [])
    if surfaces or len(curves):
        held_so_far = np.logical_or.reduce(list(masks.values()))
        slider = Slider(mesh.points, surfaces, curves, feature_angle, held_so_far, surface)
        masks["corner"] = _mask(P, slider.corners)
        if not len(slider.nodes):
            slider = None
    fixed_mask = np.zeros(P, dtype=bool)
    counts = {}
    for reason in REASONS:
        counts[reason] = int((masks[reason] & ~fixed_mask).sum())
        fixed_mask |= masks[reason]
    return NodeRoles(fixed_mask, slider, name, counts, found)


def _unsupported_nodes(mesh: Mesh, measured: np.ndarray | None) -> np.ndarray:
    """Nodes of the volume cells the kernels do not evaluate: quadratic and unknown volume
    cells, and polyhedra that are no table type."""
    if measured is None:
        from .arrays import mesh_arrays

        measured = mesh_arrays(mesh).global_ids
    off = mesh.block_offsets()
    volume = [
        np.arange(off[i], off[i + 1])
        for i, b in enumerate(mesh.blocks)
        if not is_lower_dimensional(b.type)
    ]
    ids = np.concatenate(volume) if volume else np.zeros(0, dtype=np.int64)
    return mesh.cell_nodes(np.setdiff1d(ids, measured))


def _nodes_of(polygons: list[np.ndarray]) -> np.ndarray:
    parts = [p.ravel() for p in polygons]
    return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)

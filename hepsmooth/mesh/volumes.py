"""The volume of each region, and the correction that gives sliding boundaries theirs back.

Sliding nodes stay on the boundary surface (:mod:`~hepsmooth.mesh.sliding`), but a node
that moves along a curved boundary still changes the volume the boundary encloses: the
faceted surface lost 3.9 % of a coarse gmsh tet sphere's volume, the smooth one 0.56 %
(docs/spec.md §4.3, "The sliding surface"). :func:`volume_changes` measures each region's
change; :func:`preserve_volumes` (``smooth_mesh(preserve_volume=True)``) then moves the
sliding patch nodes of each region's boundary and of each interface along their normals by
one common distance per surface (docs/spec.md §4.3, "Volume"), solved by Newton's method on
the exact volumes.
NumPy only: about 10 s of cell volumes per 10⁶ cells per evaluation.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..elements.cells import is_volume
from .constraints import cell_regions
from .facetable import FaceTable, face_table
from .model import Mesh
from .polyfaces import ragged_take

#: Newton steps of :func:`preserve_volumes`, and the relative volume error it stops at.
VOLUME_STEPS = 6
VOLUME_TOLERANCE = 1e-12


def cell_region_ids(mesh: Mesh, region_array: str | None) -> np.ndarray:
    """Region value of every global cell ``(C,)`` float64: ``region_array``'s, or 0 for one
    region; NaN for cells that hold no volume (surface cells)."""
    if region_array is not None:
        return cell_regions(mesh, region_array)
    parts = [np.full(len(b), 0.0 if is_volume(b.type) else np.nan) for b in mesh.blocks]
    return np.concatenate(parts) if parts else np.zeros(0)


def region_volumes(mesh: Mesh, P: np.ndarray, region: np.ndarray) -> dict[float, float]:
    """``{region value: volume}`` of the mesh's cells at positions ``P`` (length³)."""
    vol = mesh.with_points(P).cell_volumes()
    ok = np.isfinite(region) & np.isfinite(vol)
    keys, inverse = np.unique(region[ok], return_inverse=True)
    sums = np.bincount(inverse, weights=vol[ok], minlength=len(keys))
    return {float(k): float(s) for k, s in zip(keys, sums, strict=True)}


def volumes_before_after(mesh: Mesh, P: np.ndarray, region_array: str | None):
    """``(before, after)``: :func:`region_volumes` at ``mesh.points`` and at ``P``."""
    region = cell_region_ids(mesh, region_array)
    return region_volumes(mesh, mesh.points, region), region_volumes(mesh, P, region)


def relative_changes(before: dict, after: dict, region_array: str | None) -> dict[str, float]:
    """``{region: after / before - 1}`` (region names: the region array's values, ``"all"``
    for one region)."""
    name = (lambda r: f"{r:g}") if region_array is not None else (lambda r: "all")
    return {name(r): after[r] / before[r] - 1.0 for r in before if before[r] != 0}


def volume_changes(mesh: Mesh, P: np.ndarray, region_array: str | None) -> dict[str, float]:
    """``{region: volume after / volume before - 1}`` between ``mesh.points`` and ``P``
    (region names: the region array's values, ``"all"`` for one region)."""
    return relative_changes(*volumes_before_after(mesh, P, region_array), region_array)


def _surface_groups(t: FaceTable, P: np.ndarray, region: np.ndarray, movable: np.ndarray):
    """The surfaces that bound the regions at ``P``: ``(jacobian (R, G), group per node (P,),
    unit normal per node (P, 3), the regions (R,))``.

    A group is the boundary of one region or the interface between two (the faces of ``t``,
    the mesh's :func:`~hepsmooth.mesh.facetable.face_table`; an interface's faces oriented
    out of its lower region). A ``movable`` node on the faces of one group only gets that
    group (else -1) and its unit area normal ``n_i``; ``jacobian[r, g]``: how region ``r``'s
    volume changes per unit distance that the nodes of group ``g`` move along their normals
    (``Σ |a_i|``, signed: + where the normal points out of ``r``; ``a_i`` the node's share of
    its faces' area vectors).
    """
    lo_hi = np.stack([region[t.owner], np.where(t.neighbour >= 0, region[t.neighbour], np.nan)], 1)
    boundary = t.neighbour < 0
    between = ~boundary & (lo_hi[:, 0] != lo_hi[:, 1])
    keep = boundary | between
    sign = np.where(between & (lo_hi[:, 0] > lo_hi[:, 1]), -1.0, 1.0)  # out of the lower region
    pair = np.sort(lo_hi, axis=1)  # boundary faces: (region, NaN)
    pair[boundary] = lo_hi[boundary]
    keys, group = np.unique(np.nan_to_num(pair[keep], nan=np.inf), axis=0, return_inverse=True)
    group = np.asarray(group).ravel()
    faces = np.flatnonzero(keep)
    sizes = t.sizes()[faces]
    _, nodes = ragged_take(t.offsets, t.nodes, faces)
    x = P[nodes]
    nxt = np.arange(len(nodes)) + 1
    ends = np.cumsum(sizes)
    nxt[ends - 1] = ends - sizes
    face = np.repeat(np.arange(len(faces)), sizes)
    area = np.zeros((len(faces), 3))
    np.add.at(area, face, 0.5 * np.cross(x, x[nxt]))
    share = (area * (sign[faces] / sizes)[:, None])[face]
    node_area = np.zeros((len(P), 3))
    np.add.at(node_area, nodes, share)
    low = np.full(len(P), len(keys))
    high = np.full(len(P), -1)
    np.minimum.at(low, nodes, group[face])
    np.maximum.at(high, nodes, group[face])
    node_group = np.where(low == high, low, -1)
    length = np.linalg.norm(node_area, axis=1)
    node_group[(length == 0) | ~movable] = -1
    normal = np.where(node_group[:, None] >= 0, node_area / np.maximum(length, 1e-300)[:, None], 0)
    regions = np.unique(region[np.isfinite(region)])
    jac = np.zeros((len(regions), len(keys)))
    for g, (a, b) in enumerate(keys):
        w = length[node_group == g].sum()
        jac[np.searchsorted(regions, a), g] += w
        if np.isfinite(b):
            jac[np.searchsorted(regions, b), g] -= w
    return jac, node_group, normal, regions


def preserve_volumes(
    mesh: Mesh,
    P: np.ndarray,
    movable: np.ndarray,
    region_array: str | None,
    accept: Callable[[np.ndarray], bool],
) -> tuple[np.ndarray, dict[str, float]]:
    """``P`` with each region's volume back at the input's (``mesh.points``), and the
    relative change each region had before the correction.

    ``movable (P,)`` bool: the nodes that may move (the sliding patch nodes). The nodes of
    each bounding surface (a region's boundary, the interface of two regions:
    :func:`_surface_groups`) move along their unit area normals by one distance ``δ_g`` per
    surface; the ``δ`` solve ``J δ = V(input) − V(P)`` in the least-squares, minimum-norm
    sense (``J``: the volume change per unit ``δ``), repeated (Newton's method on the exact
    volumes) :data:`VOLUME_STEPS` times or until every region is within
    :data:`VOLUME_TOLERANCE`. ``accept(P)``: whether the corrected mesh may be kept (every
    cell still valid); if not, ``P`` is returned unchanged.
    """
    region = cell_region_ids(mesh, region_array)
    target = region_volumes(mesh, mesh.points, region)
    table = face_table(mesh)
    Q = np.array(P, dtype=np.float64)
    changes = None
    for _ in range(VOLUME_STEPS):
        now = region_volumes(mesh, Q, region)
        jac, node_group, normal, regions = _surface_groups(table, Q, region, movable)
        want = np.array([target[float(r)] for r in regions])
        have = np.array([now[float(r)] for r in regions])
        if changes is None:
            changes = {float(r): float(h / w - 1.0)
                       for r, h, w in zip(regions, have, want, strict=True) if w}  # fmt: skip
        if np.all(np.abs(have - want) <= VOLUME_TOLERANCE * np.abs(want)):
            break
        delta = np.linalg.lstsq(jac, want - have, rcond=None)[0]
        moving = node_group >= 0
        Q[moving] += delta[node_group[moving], None] * normal[moving]
    out = Q.astype(P.dtype, copy=False)
    name = (lambda r: f"{r:g}") if region_array is not None else (lambda r: "all")
    return (out if accept(out) else P), {name(r): c for r, c in (changes or {}).items()}

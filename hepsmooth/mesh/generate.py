"""Sample meshes: a conforming honeycomb of heptahedra and square pyramids.

The shipped sample files are made with::

    hepsmooth generate honeycomb data/honeycomb.vtu --nx 6 --ny 6 --nz 4
    hepsmooth generate honeycomb data/honeycomb_distorted.vtu --distort 0.3 --seed 1

(6 × 6 × 4 prisms, 7 cells each: 1008 cells; see :func:`honeycomb`.)
"""

from __future__ import annotations

import numpy as np

from ..elements.cells import CELL_TYPES
from ..errors import InputError
from .model import CellBlock, Mesh

#: Default prism height / edge length: the height that maximises the heptahedron's
#: mean ratio (apex height 0.913 × base circumradius, docs/spec.md §2.3); the side pyramids
#: are within 0.1 % of their own best there (0.7318 vs 0.7322 at 0.949).
DEFAULT_HEIGHT = 0.913

# Corner k of a pointy-top hexagon sits at angle 30° + 60°k. In units of
# (√3/2 · edge, edge/2) its offset from the center is an integer pair, so shared
# corners of neighbouring hexagons get identical integer keys: no rounding needed.
_CORNER_DX = np.array([1, 0, -1, -1, 0, 1])
_CORNER_DY = np.array([1, 2, 1, -1, -2, -1])

# Local node ids of one prism: 0..5 bottom corners, 6..11 top corners (counter-
# clockwise seen from above), 12 the center node its cells share as apex.
_BOTTOM = np.arange(6)
_TOP = np.arange(6, 12)
_CENTRE = 12


def _templates(height: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Local heptahedron ``(7,)`` and pyramid ``(6, 5)`` node lists for even and odd layers.

    Even layers: heptahedron base = bottom hexagon, apex = top center. Odd layers:
    base = top hexagon, apex = bottom center (the center shared with the layer below),
    so neighbouring layers meet hexagon-to-hexagon or fan-to-fan. Orientation is
    fixed on a reference prism: any cell with negative volume has its base reversed.
    """
    from ..elements.quality import volume

    t = np.pi / 6 + np.arange(6) * np.pi / 3
    ring = np.column_stack([np.cos(t), np.sin(t), np.zeros(6)])
    heps, pyrs = [], []
    for parity in (0, 1):
        centre_z = height if parity == 0 else 0.0
        ref = np.vstack([ring, ring + np.array([0.0, 0.0, height]), [[0.0, 0.0, centre_z]]])
        base = _BOTTOM if parity == 0 else _TOP
        hep = np.append(base, _CENTRE)
        k = np.arange(6)
        pyr = np.column_stack(
            [_BOTTOM[k], _BOTTOM[(k + 1) % 6], _TOP[(k + 1) % 6], _TOP[k], np.full(6, _CENTRE)]
        )
        if volume(ref[hep]) < 0:
            hep = hep[[0, 5, 4, 3, 2, 1, 6]]
        flip = volume(ref[pyr]) < 0
        pyr[flip] = pyr[flip][:, [0, 3, 2, 1, 4]]
        heps.append(hep)
        pyrs.append(pyr)
    return heps, pyrs


def _tiling(nx: int, ny: int, edge: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``nx × ny`` pointy-top hexagons, odd rows shifted by half a hexagon.

    Returns ``(corners (V, 2), corner ids (nx*ny, 6), centers (nx*ny, 2))``, corners
    merged, coordinates in length units.
    """
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel(), j.ravel()
    cx = 2 * i + (j % 2)  # center in units of √3/2 · edge
    cy = 3 * j  # center in units of edge / 2
    kx = cx[:, None] + _CORNER_DX
    ky = cy[:, None] + _CORNER_DY
    keys = np.stack([kx.ravel(), ky.ravel()], axis=1)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    unit = np.array([np.sqrt(3.0) / 2.0 * edge, edge / 2.0])
    corners = unique * unit
    centers = np.column_stack([cx, cy]) * unit
    return corners, inverse.reshape(-1, 6), centers


def _check_size(name: str, value: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _tiling_args(nx, ny, nz, distort, edge, height, default_height) -> tuple[int, int, int, float]:
    """Validated ``(nx, ny, nz, height)`` of a honeycomb generator; clear errors otherwise."""
    nx, ny, nz = (_check_size(n, v) for n, v in (("nx", nx), ("ny", ny), ("nz", nz)))
    if not edge > 0 or not np.isfinite(edge):
        raise InputError(f"edge must be a positive length, got {edge!r}")
    h = float(default_height) if height is None else float(height)
    if not h > 0 or not np.isfinite(h):
        raise InputError(f"height must be a positive length, got {height!r}")
    if not distort >= 0 or not np.isfinite(distort):
        raise InputError(f"distort must be >= 0 (a fraction of the edge length), got {distort!r}")
    _check_memory(nx * ny * nz)
    return nx, ny, nz, h


#: Bytes the generator holds per hexagonal column cell (points, connectivity, temporaries;
#: measured: a 60 x 60 x 40 honeycomb, 144 000 columns, peaks at ~1.1 GB).
BYTES_PER_COLUMN = 8_000


def _check_memory(columns: int) -> None:
    """Refuse a honeycomb whose arrays would not fit in the machine's memory."""
    import os

    need = columns * BYTES_PER_COLUMN
    try:
        have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return
    if need > have:
        raise InputError(
            f"a honeycomb of {columns:.3g} hexagonal columns needs about {need / 2**30:.3g} GiB"
            f" of memory; this machine has {have / 2**30:.3g} GiB (choose smaller --nx/--ny/--nz)"
        )


def _structure(nx: int, ny: int, nz: int, edge: float, height: float) -> Mesh:
    corners, corner_ids, centers = _tiling(nx, ny, edge)
    nv, nh = len(corners), len(centers)
    levels = np.arange(nz + 1) * height
    n_centre_levels = (nz + 1) // 2  # centers sit on odd levels 1, 3, 5, ...
    ring_pts = np.column_stack(
        [np.tile(corners, (nz + 1, 1)), np.repeat(levels, nv)]
    )  # node id = level * V + corner
    centre_z = levels[2 * np.arange(n_centre_levels) + 1]
    centre_pts = np.column_stack([np.tile(centers, (n_centre_levels, 1)), np.repeat(centre_z, nh)])
    points = np.vstack([ring_pts, centre_pts])

    layer = np.repeat(np.arange(nz), nh)  # prism p = layer * nh + hexagon
    hexagon = np.tile(np.arange(nh), nz)
    local = np.empty((nz * nh, 13), dtype=np.int64)
    local[:, _BOTTOM] = layer[:, None] * nv + corner_ids[hexagon]
    local[:, _TOP] = (layer[:, None] + 1) * nv + corner_ids[hexagon]
    local[:, _CENTRE] = (nz + 1) * nv + (layer // 2) * nh + hexagon

    heps, pyrs = _templates(height / edge)
    odd = (layer % 2 == 1)[:, None]
    hep = np.where(odd, local[:, heps[1]], local[:, heps[0]])
    pyr = np.where(odd[:, :, None], local[:, pyrs[1]], local[:, pyrs[0]]).reshape(-1, 5)
    return Mesh(points, [CellBlock("heptahedron", hep), CellBlock("pyramid", pyr)])


def _random_ball(rng: np.random.Generator, n: int, radius: np.ndarray) -> np.ndarray:
    """``n`` points uniform in balls of radii ``radius`` (``(n,)``), ``(n, 3)``."""
    d = rng.standard_normal((n, 3))
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    return d * (radius[:, None] * rng.random((n, 1)) ** (1.0 / 3.0))


def _invalid_nodes(mesh: Mesh, A, points: np.ndarray) -> np.ndarray:
    """Point ids of the cells of ``mesh`` (mesh arrays ``A``) invalid at ``points``."""
    from . import passes

    q, ok = np.empty(A.num_cells), np.empty(A.num_cells, dtype=bool)
    for t, (c0, c1) in A.type_ranges.items():
        passes.range_kernels(A, t).evaluate(points, c0, c1, A.cptr, A.cnodes, q, ok)
    return mesh.cell_nodes(A.global_ids[~ok])


def distort_interior(
    mesh: Mesh,
    distort: float,
    seed: int = 0,
    edge: float | np.ndarray = 1.0,
    redraws: int = 10,
) -> Mesh:
    """Move every interior node randomly by up to ``distort × edge``, keeping all cells valid.

    ``edge``: one length, or one per node ``(P,)`` (e.g. its shortest edge, for
    meshes of varying size). Moves are uniform in a ball. Nodes of cells made
    invalid are re-drawn up to ``redraws`` times, then their moves are halved, and
    finally dropped, so this ends with every cell valid that was valid before. Boundary
    nodes (:meth:`Mesh.boundary_nodes`) and the nodes of cells invalid already (such as
    polyhedra not star-shaped about their centroid, docs/spec.md §4.6) never move.
    """
    from .arrays import mesh_arrays

    rng = np.random.default_rng(seed)
    A = mesh_arrays(mesh)
    moving = np.ones(mesh.num_points, dtype=bool)
    moving[mesh.boundary_nodes()] = False
    moving[_invalid_nodes(mesh, A, mesh.points)] = False
    disp = np.zeros_like(mesh.points)
    radius = distort * np.broadcast_to(np.asarray(edge, dtype=np.float64), moving.shape)
    ids = np.flatnonzero(moving)
    disp[ids] = _random_ball(rng, len(ids), radius[ids])
    for attempt in range(redraws + 20):
        bad = _invalid_nodes(mesh, A, mesh.points + disp)
        bad = bad[moving[bad]]
        if len(bad) == 0:
            break
        if attempt < redraws:
            disp[bad] = _random_ball(rng, len(bad), radius[bad])
        else:
            disp[bad] *= 0.5
    while True:  # last resort: put the nodes of invalid cells back (terminates, see above)
        bad = _invalid_nodes(mesh, A, mesh.points + disp)
        bad = bad[np.any(disp[bad] != 0.0, axis=1)]
        if len(bad) == 0:
            break
        disp[bad] = 0.0
    return mesh.with_points(mesh.points + disp)


def honeycomb(
    nx: int,
    ny: int,
    nz: int,
    distort: float = 0.0,
    seed: int = 0,
    edge: float = 1.0,
    height: float | None = None,
) -> Mesh:
    """A conforming mesh of heptahedra and square pyramids on a hexagonal tiling.

    ``nx × ny`` pointy-top hexagons (edge ``edge``, odd rows shifted by half a
    hexagon) are extruded into ``nz`` layers of hexagonal prisms of height
    ``height`` (default ``0.913 × edge``: the heptahedron height / circumradius
    with the best mean ratio). Each prism splits into one heptahedron and six
    square pyramids (base = a side quad) sharing one apex on the prism axis:
    the top center in even layers (heptahedron base = bottom hexagon), the bottom
    center in odd layers (base = top hexagon), so that layers meet face to face.
    Shared nodes are merged. All cells are positively oriented.

    ``distort > 0`` moves interior nodes randomly by up to ``distort × edge``
    (seeded by ``seed``) while keeping every cell valid (:func:`distort_interior`).

    Parameters
    ----------
    nx, ny, nz : int >= 1
        Hexagons per row, rows, layers.
    distort : float >= 0
        Largest random displacement of an interior node, as a fraction of ``edge``.
    seed : int
        Seed of the displacements.
    edge : float > 0
        Hexagon edge length.
    height : float > 0, optional
        Layer height; default ``0.913 × edge``.

    Returns
    -------
    Mesh
        A ``"heptahedron"`` block (``nx·ny·nz`` cells, prism order: layer-major) and a
        ``"pyramid"`` block (six per prism, same order).

    Raises
    ------
    InputError
        A size is not a positive integer, ``edge`` or ``height`` not a positive length,
        ``distort`` negative, or the mesh would not fit in the machine's memory.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> hs.honeycomb(2, 2, 1)
    <hepsmooth.Mesh: 36 points; cells heptahedron: 4, pyramid: 24>
    >>> mesh = hs.honeycomb(2, 2, 2, distort=0.3, seed=1)  # interior nodes moved
    >>> all(bool(q.valid.all()) for q in hs.cell_quality(mesh).values())
    True
    """
    nx, ny, nz, h = _tiling_args(nx, ny, nz, distort, edge, height, DEFAULT_HEIGHT * edge)
    mesh = _structure(nx, ny, nz, float(edge), h)
    if distort > 0:
        mesh = distort_interior(mesh, float(distort), seed=seed, edge=float(edge))
    return mesh


def prism_honeycomb(
    nx: int,
    ny: int,
    nz: int,
    distort: float = 0.0,
    seed: int = 0,
    edge: float = 1.0,
    height: float | None = None,
) -> Mesh:
    """The same hexagonal tiling as :func:`honeycomb`, extruded into ``nz`` layers of
    hexagonal prisms (``hexa_prism``, VTK 16), not split: a ``"hexa_prism"`` block of
    ``nx·ny·nz`` cells, layer-major, positively oriented. ``height``: default ``edge``
    (the regular prism, quality 1). ``distort``: as in :func:`honeycomb`.
    """
    nx, ny, nz, h = _tiling_args(nx, ny, nz, distort, edge, height, edge)
    corners, corner_ids, _ = _tiling(nx, ny, float(edge))
    nv = len(corners)
    points = np.column_stack([np.tile(corners, (nz + 1, 1)), np.repeat(np.arange(nz + 1) * h, nv)])
    layer = np.repeat(np.arange(nz), len(corner_ids))[:, None]
    ring = np.tile(corner_ids, (nz, 1))
    cells = np.hstack([layer * nv + ring, (layer + 1) * nv + ring])
    block = CellBlock("hexa_prism", cells)
    if (Mesh(points, [block]).cell_volumes() < 0).any():  # the tiling walks clockwise
        block = CellBlock("hexa_prism", cells[:, CELL_TYPES["hexa_prism"].mirror])
    mesh = Mesh(points, [block])
    if distort > 0:
        mesh = distort_interior(mesh, float(distort), seed=seed, edge=float(edge))
    return mesh


def shortest_edges(mesh: Mesh) -> np.ndarray:
    """Length of the shortest cell edge at each node, ``(P,)`` (inf for nodes of no volume
    cell the kernels measure): the ``edge`` of :func:`distort_interior` for meshes of
    varying size. General polyhedra count with the edges of their faces."""
    from .arrays import mesh_arrays

    out = np.full(mesh.num_points, np.inf)
    e = mesh_arrays(mesh).edge_pairs
    length = np.linalg.norm(mesh.points[e[:, 0]] - mesh.points[e[:, 1]], axis=1)
    np.minimum.at(out, e[:, 0], length)
    np.minimum.at(out, e[:, 1], length)
    return out

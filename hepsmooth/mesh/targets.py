"""Target shapes and sizes of the cells (docs/spec.md §4.11): what "quality 1" means per cell.

Every method measures a cell against a *target* and moves it toward that target. A target
is an affine map per cell, ``W_c`` (3 × 3, symmetric positive definite), that carries the
type's *reference cell* — its ideal cell (``CellType.ideal``) scaled to mean edge length 1
— to the target cell; the kernels measure and transform ``W_c^{-1} (x - x_0)``
(:mod:`hepsmooth.kernels.mesh.frames`). The kinds (:data:`TARGETS`):

* ``"regular"``: no map; every cell is pulled toward its type's ideal cell at its own size
  (the seed paper's GETMe, and hepsmooth before targets).
* ``"initial-size"``: the ideal shape at the size of the start mesh: ``W_c = h_c I``,
  ``h_c`` the cell's mean edge length, averaged over its neighbourhood (below).
* ``"initial"``: the start mesh's own shape and size, the noise averaged out. The cell's
  least-squares affine fit to the reference, ``A_c = D_c^T R (R^T R)^{-1}`` (``D_c``,
  ``R``: the cell's and the reference's nodes about their centroids, ``(k, 3)``), gives
  ``W_c = (A_c A_c^T)^{1/2}`` (its stretch: the rotation of the polar decomposition does
  not change a mean ratio or a GETMe step); a general polyhedron, which has no reference
  cell, takes the stretch of its node cloud, ``(Cov_c)^{1/2}`` scaled so that the cell has
  mean edge 1 in its frame. A cell whose fit is not positive (inverted, flat) takes
  ``h_c I``. The maps are then averaged over the cell's neighbourhood (below), so that
  the design (boundary-layer stretch, a grading) is kept and the noise of a single cell
  is not.
* ``"auto"`` (the default of :func:`hepsmooth.smooth_mesh`): ``"initial"`` for a mesh
  built with intent — strongly stretched cells (boundary layers) or graded sizes
  (:func:`intent`) — else ``"regular"``.
* ``"field"``: a point- or cell-data array of the mesh: a size ``h`` (one value per point
  or cell: ``W = h I``) or a metric tensor ``M`` (9 values, or 6 in VTK's order ``xx, yy,
  zz, xy, yz, xz``; the unit ball of the metric is the target: ``W = M^{-1/2}``, as gmsh's
  and Mmg's anisotropic size fields mean it). Point values are averaged over each cell's
  nodes (log-Euclidean).

The averaging (:func:`smoothed_maps`), per cell type and, within a type, the boundary-layer
cells apart from the others: the value at the cell's centroid of the affine least-squares
fit of ``W`` over the cell's neighbourhood, the cells of its group sharing a node with it
(:func:`neighbourhood_fit`; weights: first each node averages over its cells, then each
cell over its nodes), at the size (determinant) of the same fit of ``log W``. A field
linear in space comes back exactly — the layer heights of a geometric boundary layer are
(``h_k = h_1 + (g - 1) z_k``), at the wall too — while the noise of single cells is
averaged over some twenty neighbours. Where the fit is not safely positive definite, the
log-Euclidean mean of the neighbourhood is taken. The boundary layers a smoothing run keeps
(their column edges already averaged along each layer, spec §4.10) keep their own maps.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from ..elements.cells import CELL_TYPES, TYPE_NAMES
from ..errors import InputError
from ..kernels.mesh import NO_FRAMES, Frames
from .arrays import POLY_TYPE, MeshArrays, mesh_arrays
from .foreign import check_mesh
from .layers import find_layers
from .model import Mesh
from .options import TARGETS, check_kind

AUTO, REGULAR, INITIAL_SIZE, INITIAL, FIELD = TARGETS
#: ``"auto"`` takes the initial target when at least ``INTENT_SHARE`` of the cells are
#: *layer cells* — stretched ``INTENT_STRETCH`` : 1 or more (their fitted stretch, averaged
#: over the neighbourhood) and upright (:data:`UPRIGHT_AXES`) — or the cells' sizes
#: (averaged likewise) span ``INTENT_GRADING`` : 1 between their 5 % and 95 % quantiles.
#: Measured (docs/decisions.md, "Targets"): noisy isotropic gmsh meshes reach stretches of
#: 4.5 at their 99th percentile and size spans of 1.4; gmsh's 12-layer prism plate has 35 %
#: of its cells stretched over 5:1.
INTENT_STRETCH, INTENT_SHARE, INTENT_GRADING = 5.0, 0.01, 3.0
#: Pairs of reference axes (x, y, z of ``reference_cell``) whose images in a layer cell stay
#: within ``|cos| < INTENT_SKEW`` of a right angle: a box, an upright prism. A cell sheared
#: as far (the top layer of a sheared extrusion: 0.95) is a distorted cell, not a design;
#: the other types never count as layer cells.
UPRIGHT_AXES = {
    "hexahedron": ((0, 1), (0, 2), (1, 2)),
    "wedge": ((0, 2), (1, 2)),
    "penta_prism": ((0, 2), (1, 2)),
    "hexa_prism": ((0, 2), (1, 2)),
}
INTENT_SKEW = 0.3


@dataclass(frozen=True, eq=False)
class CellTargets:
    """The targets of a mesh's cells (:func:`cell_targets`): ``kind`` (:data:`TARGETS`),
    ``forward (C, 3, 3)`` the maps ``W_c`` of its measured cells, ``global_ids (C,)`` each
    one's index among the mesh's cells (the order of ``MeshArrays``).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> t = hs.cell_targets(hs.honeycomb(1, 1, 1), "initial-size")
    >>> t.kind, t.forward.shape
    ('initial-size', (7, 3, 3))
    """

    kind: str
    forward: np.ndarray
    global_ids: np.ndarray

    def frames_for(self, A: MeshArrays) -> Frames:
        """The kernels' ``Frames`` for the cells of ``A`` (the same mesh's cells, any subset
        of those measured here); the regular target: ``NO_FRAMES``."""
        if self.kind == REGULAR:
            return NO_FRAMES
        top = max(self.global_ids.max(initial=-1), A.global_ids.max(initial=-1))
        where = np.full(int(top) + 1, -1, dtype=np.int64)
        where[self.global_ids] = np.arange(len(self.global_ids))
        rows = where[A.global_ids]
        if (rows < 0).any():
            raise InputError(
                f"the targets were made for other cells ({int((rows < 0).sum())} of this mesh's "
                "cells have none): make them from the mesh that is measured"
            )
        return frames(self.forward[rows])


def frames(W: np.ndarray) -> Frames:
    """The kernels' record of the maps ``W (C, 3, 3)`` and their inverses (float64,
    C-contiguous, read-only)."""
    W = np.array(W, dtype=np.float64, order="C")  # a copy: the caller's array stays writeable
    inverse = np.ascontiguousarray(np.linalg.inv(W)) if len(W) else W.copy()
    W.flags.writeable = False
    inverse.flags.writeable = False
    return Frames(W, inverse)


def cell_targets(mesh: Mesh, target: str = INITIAL, field: str | None = None) -> CellTargets:
    """The targets of the cells of ``mesh`` (docs/spec.md §4.11), made from its points.

    Parameters
    ----------
    mesh : Mesh, meshio.Mesh or a pyvista/VTK unstructured grid
        The mesh the targets describe: for ``"initial"`` and ``"initial-size"``, the start
        of a smoothing run (the input, before smoothing).
    target : {"auto", "regular", "initial-size", "initial", "field"}, default "initial"
        The kind (module docstring; ``"auto"``: ``"initial"`` for a mesh built with intent,
        else ``"regular"``, :func:`intent`).
    field : str, optional
        The point- or cell-data array of ``target="field"``.

    Returns
    -------
    CellTargets
        Pass it as ``target=`` to :func:`hepsmooth.cell_quality` to measure another mesh of
        the same cells (the smoothed one) against these targets.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> corners = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
    ...            [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
    >>> cube = hs.Mesh(corners, [hs.CellBlock("hexahedron", [list(range(8))])])
    >>> slab = cube.with_points(cube.points * [1.0, 1.0, 0.1])  # a layer cell, 10:1
    >>> # against the cube: 3 det^(2/3) / |J|^2 = 3 (0.1)^(2/3) / 2.01 at every corner
    >>> round(float(hs.cell_quality(slab, energy=False)["hexahedron"].quality[0]), 4)
    0.3216
    >>> t = hs.cell_targets(slab, "initial")
    >>> round(float(hs.cell_quality(slab, energy=False, target=t)["hexahedron"].quality[0]), 9)
    1.0
    """
    mesh = check_mesh(mesh)
    A = mesh_arrays(mesh)
    kind = resolve(check_kind(target, field), A, mesh.points)[0]
    return CellTargets(kind, target_maps(mesh, A, kind, field), A.global_ids)


def layer_cells(mesh: Mesh, found=None) -> np.ndarray:
    """``(num_cells,)`` bool: the cells of boundary-layer columns (``mesh.layers``; ``found``:
    the ``Layers`` already found, else found here). Their targets are averaged apart from
    the others: a layer's top is a jump of the design, not noise."""
    if found is None:
        found = find_layers(mesh)
    return found.level > 0


def intent(A: MeshArrays, P: np.ndarray) -> str | None:
    """Why the cells of ``A`` at ``P`` look built with intent (the ``"auto"`` rule, see
    :data:`INTENT_STRETCH`), as a phrase, or None."""
    if A.num_cells == 0:
        return None
    P = np.asarray(P, dtype=np.float64)
    fit = affine_fits(A, P)
    stretch = np.exp(neighbourhood_mean(A, np.log(stretch_ratios(fit))[:, None])[:, 0])
    share = float(np.mean((stretch >= INTENT_STRETCH) & _upright(A, fit)))
    if share >= INTENT_SHARE:
        return (f"{100 * share:.0f} % of the cells are layer cells, upright and stretched "
                f"{INTENT_STRETCH:g}:1 or more")  # fmt: skip
    size = np.exp(neighbourhood_mean(A, np.log(mean_edges(A, P))[:, None])[:, 0])
    lo, hi = np.quantile(size, [0.05, 0.95])
    if hi >= INTENT_GRADING * lo:
        return f"cell sizes graded {hi / lo:.1f}:1"
    return None


def resolve(kind: str, A: MeshArrays, P: np.ndarray) -> tuple[str, str | None]:
    """``(kind, why)``: ``"auto"`` made ``"initial"`` or ``"regular"`` by :func:`intent`."""
    if kind != AUTO:
        return kind, None
    why = intent(A, P)
    return (INITIAL, why) if why else (REGULAR, None)


def target_maps(mesh: Mesh, A: MeshArrays, kind: str, field: str | None = None,
                layers=None) -> np.ndarray:  # fmt: skip
    """``W (C, 3, 3)`` of the cells of ``A`` at the points of ``mesh`` (``(0, 3, 3)`` for the
    regular target; ``"auto"`` resolved by :func:`resolve`). ``layers``: the boundary layers
    (``Layers``) a smoothing run keeps (their heights already averaged along each layer,
    §4.10): their cells keep their own maps, unsmoothed; None: they are found here and
    smoothed apart from the other cells (:func:`layer_cells`)."""
    P = np.asarray(mesh.points, dtype=np.float64)
    kind = resolve(kind, A, P)[0]
    if kind == REGULAR or A.num_cells == 0:
        return np.zeros((0, 3, 3))
    if kind == FIELD:
        return _field_maps(mesh, A, field)
    h = mean_edges(A, P)
    group = layer_cells(mesh, layers)[A.global_ids]
    W = h[:, None, None] * np.eye(3) if kind == INITIAL_SIZE else _fits(A, P, h)
    out = smoothed_maps(A, P, W, group)
    if layers is not None:  # the run's layers, their column edges averaged: the design
        out[group] = W[group]
    return out


def smoothed_maps(A: MeshArrays, P: np.ndarray, W: np.ndarray,
                  group: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """The cells' maps ``W (C, 3, 3)`` (SPD) with the noise averaged out, each type — and
    within a type, each ``group (C,) bool`` (the boundary-layer cells) — on its own
    (:func:`smoothed_type_maps`): where a boundary layer's wedges meet the tets above them,
    or its last thin hexahedra the cubes above, the change is the design, not noise."""
    out = np.empty_like(W)
    group = np.zeros(A.num_cells, dtype=bool) if group is None else group
    for c0, c1 in A.type_ranges.values():
        for g in (False, True):
            cells = c0 + np.flatnonzero(group[c0:c1] == g)
            if len(cells):
                sub, node_ids = A.subset(cells)
                out[cells] = smoothed_type_maps(sub, P[node_ids], W[cells])
    return out


def smoothed_type_maps(A: MeshArrays, P: np.ndarray, W: np.ndarray) -> np.ndarray:
    """:func:`smoothed_maps` over the cells of ``A``: the shape of the affine fit of ``W``
    over each cell's neighbourhood (:func:`neighbourhood_fit`), which keeps a linear
    grading exactly, at the size (``det``) of the same fit of ``log W``, which does not
    inflate it (the determinant of a mean of stretches exceeds their mean determinant);
    where the fit of ``W`` is not safely positive definite (its smallest eigenvalue below a
    tenth of the log-Euclidean mean's), the log-Euclidean mean."""
    fit = neighbourhood_fit(A, P, W.reshape(-1, 9)).reshape(-1, 3, 3)
    fit = 0.5 * (fit + np.swapaxes(fit, -1, -2))
    log_w = spd_log(W).reshape(-1, 9)
    mean = spd_exp(neighbourhood_mean(A, log_w))
    lam_fit = np.linalg.eigvalsh(fit)[:, 0]
    lam_mean = np.linalg.eigvalsh(mean)[:, 0]
    good = lam_fit > 0.1 * lam_mean
    log_fit = neighbourhood_fit(A, P, log_w)  # trace(log W) = log det W
    log_det = log_fit[:, 0] + log_fit[:, 4] + log_fit[:, 8]
    scale = np.exp((log_det - np.log(np.where(good, np.linalg.det(fit), 1.0))) / 3.0)
    return np.where(good[:, None, None], fit * scale[:, None, None], mean)


@cache
def reference_cell(name: str) -> np.ndarray:
    """The type's ideal cell (``CellType.ideal``) scaled to mean edge length 1, ``(k, 3)``."""
    t = CELL_TYPES[name]
    X = t.ideal(1.0)
    e = t.edges
    X = X / np.linalg.norm(X[e[:, 0]] - X[e[:, 1]], axis=1).mean()
    X.flags.writeable = False
    return X


def mean_edges(A: MeshArrays, P: np.ndarray) -> np.ndarray:
    """``(C,)`` each cell's mean edge length (its type's edges; a polyhedron's own)."""
    h = np.empty(A.num_cells)
    for t, (c0, c1) in A.type_ranges.items():
        if t == POLY_TYPE:
            edges, ptr = A.poly.edges(), A.poly.tables[8]
            lengths = np.linalg.norm(P[edges[:, 0]] - P[edges[:, 1]], axis=1)
            h[c0:c1] = np.add.reduceat(lengths, ptr[:-1]) / np.diff(ptr)
            continue
        X = _cells(A, P, t)
        e = CELL_TYPES[TYPE_NAMES[t]].edges
        h[c0:c1] = np.linalg.norm(X[:, e[:, 0]] - X[:, e[:, 1]], axis=-1).mean(axis=1)
    return h


def _cells(A: MeshArrays, P: np.ndarray, t: int) -> np.ndarray:
    """``(n, k, 3)`` the nodes of the cells of table type ``t``."""
    c0, c1 = A.type_ranges[t]
    k = CELL_TYPES[TYPE_NAMES[t]].num_nodes
    return P[A.cnodes[A.cptr[c0] : A.cptr[c1]].reshape(c1 - c0, k)]


def _fits(A: MeshArrays, P: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``(C, 3, 3)``: the stretch of each cell's affine fit to its reference (SPD), or
    ``h_c I`` where the fit is not positive."""
    return _stretches(affine_fits(A, P), h)


def affine_fits(A: MeshArrays, P: np.ndarray) -> np.ndarray:
    """``(C, 3, 3)``: each table-type cell's least-squares affine fit to its reference,
    ``A_c = D_c^T R (R^T R)^{-1}``; a general polyhedron's stretch (``Cov^{1/2}``, scaled)."""
    W = np.empty((A.num_cells, 3, 3))
    for t, (c0, c1) in A.type_ranges.items():
        if t == POLY_TYPE:
            W[c0:c1] = _poly_stretch(A, P)
            continue
        R = reference_cell(TYPE_NAMES[t])
        R = R - R.mean(axis=0)
        G = R @ np.linalg.inv(R.T @ R)  # (k, 3): A_c = D_c^T G
        X = _cells(A, P, t)
        W[c0:c1] = np.einsum("nkd,ke->nde", X - X.mean(axis=1, keepdims=True), G)
    return W


def stretch_ratios(W: np.ndarray) -> np.ndarray:
    """``(C,)`` the largest over the smallest principal stretch of each fit ``W (C, 3, 3)``:
    ``sqrt(μ_1 / μ_3)`` of the eigenvalues ``μ_1 ≥ μ_2 ≥ μ_3`` of ``G = W W^T``; 1 where the
    fit is not positive (as :func:`_stretches` takes ``h I`` there).

    Closed form (the trigonometric solution of the characteristic cubic, vectorised), with
    ``μ_3 = det(W)² / (μ_1 μ_2)``, which keeps the small eigenvalue of a thin cell accurate:
    ~30x faster than ``eigh`` for the decision of :func:`intent`, which is made on every
    default run (docs/decisions.md, "Targets").
    """
    G = W @ np.swapaxes(W, -1, -2)
    q = np.trace(G, axis1=1, axis2=2) / 3.0
    off = G[:, 0, 1] ** 2 + G[:, 0, 2] ** 2 + G[:, 1, 2] ** 2
    diag = (G[:, 0, 0] - q) ** 2 + (G[:, 1, 1] - q) ** 2 + (G[:, 2, 2] - q) ** 2
    p = np.sqrt((diag + 2.0 * off) / 6.0)
    safe = np.where(p > 0, p, 1.0)
    B = (G - q[:, None, None] * np.eye(3)) / safe[:, None, None]
    r = np.clip(np.linalg.det(B) / 2.0, -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    mu1 = np.where(p > 0, q + 2.0 * p * np.cos(phi), q)
    mu3_trig = np.where(p > 0, q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0), q)
    mu2 = 3.0 * q - mu1 - mu3_trig
    det = np.linalg.det(W)
    good = np.isfinite(det) & (det > 1e-300) & (mu2 > 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        mu3 = det**2 / (mu1 * mu2)
        ratio = np.sqrt(mu1 / mu3)
    return np.where(good & np.isfinite(ratio), np.maximum(ratio, 1.0), 1.0)


def _stretches(W: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The SPD stretch ``(W W^T)^{1/2}`` of each fit, ``h_c I`` where it is not positive."""
    det = np.linalg.det(W)
    good = np.isfinite(det) & (det > 1e-300)
    stretch = spd_sqrt(W @ np.swapaxes(W, -1, -2))
    return np.where(good[:, None, None], stretch, h[:, None, None] * np.eye(3))


def _upright(A: MeshArrays, fit: np.ndarray) -> np.ndarray:
    """``(C,)`` bool: cells of the :data:`UPRIGHT_AXES` types whose fitted axes stay within
    ``INTENT_SKEW`` of right angles."""
    out = np.zeros(A.num_cells, dtype=bool)
    for t, (c0, c1) in A.type_ranges.items():
        pairs = UPRIGHT_AXES.get(TYPE_NAMES[t]) if t != POLY_TYPE else None
        if not pairs:
            continue
        G = np.swapaxes(fit[c0:c1], -1, -2) @ fit[c0:c1]  # the images' inner products
        ok = np.ones(c1 - c0, dtype=bool)
        for i, j in pairs:
            cos = G[:, i, j] / np.sqrt(np.maximum(G[:, i, i] * G[:, j, j], 1e-300))
            ok &= np.abs(cos) < INTENT_SKEW
        out[c0:c1] = ok
    return out


def _poly_stretch(A: MeshArrays, P: np.ndarray) -> np.ndarray:
    """The general polyhedra's ``(Cov_c)^{1/2}``, scaled to mean edge 1 in the frame."""
    ptr, nodes = A.poly.node_ptr, A.poly.nodes
    k = np.diff(ptr)
    X = P[nodes]
    centre = np.add.reduceat(X, ptr[:-1]) / k[:, None]
    D = X - np.repeat(centre, k, axis=0)
    cov = np.add.reduceat(D[:, :, None] * D[:, None, :], ptr[:-1]) / k[:, None, None]
    S = spd_sqrt(cov)
    S_inv = np.linalg.inv(S)
    edges, eptr = A.poly.edges(), A.poly.tables[8]
    owner = np.repeat(np.arange(len(k)), np.diff(eptr))
    v = np.einsum("nde,ne->nd", S_inv[owner], P[edges[:, 0]] - P[edges[:, 1]])
    scale = np.add.reduceat(np.linalg.norm(v, axis=1), eptr[:-1]) / np.diff(eptr)
    return scale[:, None, None] * S


def neighbourhood_mean(A: MeshArrays, values: np.ndarray) -> np.ndarray:
    """``(C, m)``: per cell the mean over its nodes of each node's mean over its cells of
    ``values (C, m)`` (the neighbourhood averaging of the initial targets)."""
    per_slot = values[A.slot_cell]  # (S, m)
    count = np.bincount(A.cnodes, minlength=A.num_points).astype(np.float64)
    node = np.zeros((A.num_points, values.shape[1]))
    np.add.at(node, A.cnodes, per_slot)
    node /= np.maximum(count, 1.0)[:, None]
    sizes = np.diff(A.cptr)
    return np.add.reduceat(node[A.cnodes], A.cptr[:-1]) / sizes[:, None]


def centroids(A: MeshArrays, P: np.ndarray) -> np.ndarray:
    """``(C, 3)`` each cell's vertex centroid."""
    return np.add.reduceat(P[A.cnodes], A.cptr[:-1]) / np.diff(A.cptr)[:, None]


def neighbourhood_fit(A: MeshArrays, P: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``(C, m)``: per cell the value at its centroid of the affine least-squares fit of
    ``values (C, m)`` over its neighbourhood, the neighbours weighted as in
    :func:`neighbourhood_mean` (so that a field linear in space comes back exactly).

    The weighted moments of the neighbours' centroid offsets are gathered in the same two
    steps as the mean (cells to nodes, nodes to cells), each about the point it is gathered
    at (offsets stay at the cells' scale); a neighbourhood whose centroids do not span
    space gets the least-norm fit (``pinv``) in the directions they span.
    """
    x = centroids(A, P)
    cell, node = A.slot_cell, A.cnodes
    count = np.maximum(np.bincount(node, minlength=A.num_points), 1).astype(np.float64)
    sizes = np.diff(A.cptr).astype(np.float64)

    def to_nodes(col):
        return np.bincount(node, weights=col, minlength=A.num_points) / count

    def to_cells(col):
        return np.add.reduceat(col, A.cptr[:-1]) / sizes

    d = x[cell] - P[node]  # (S, 3) offsets of a slot's cell from its node
    e = -d  # the node's offset from the cell, in step 2
    m1 = np.stack([to_nodes(d[:, i]) for i in range(3)], axis=1)[node]  # (S, 3)
    m2 = np.stack([to_nodes(d[:, i] * d[:, j]) for i in range(3) for j in range(3)],
                  axis=1).reshape(-1, 3, 3)[node]  # fmt: skip
    M1 = np.stack([to_cells(m1[:, i] + e[:, i]) for i in range(3)], axis=1)
    shifted = m2 + e[:, :, None] * m1[:, None, :] + m1[:, :, None] * e[:, None, :]
    shifted += e[:, :, None] * e[:, None, :]
    M2 = np.stack([to_cells(shifted[:, i, j]) for i in range(3) for j in range(3)], axis=1)
    cov = M2.reshape(-1, 3, 3) - M1[:, :, None] * M1[:, None, :]
    inverse = np.linalg.pinv(cov, rcond=1e-10, hermitian=True)
    out = np.empty_like(values, dtype=np.float64)
    for k in range(values.shape[1]):
        f = values[cell, k]
        f0 = to_nodes(f)[node]
        f1 = np.stack([to_nodes(d[:, i] * f) for i in range(3)], axis=1)[node]
        F0 = to_cells(f0)
        F1 = np.stack([to_cells(f1[:, i] + e[:, i] * f0) for i in range(3)], axis=1)
        cross = F1 - M1 * F0[:, None]
        b = np.einsum("nij,nj->ni", inverse, cross)
        out[:, k] = F0 - np.einsum("ni,ni->n", b, M1)
    return out


def _spd_apply(M: np.ndarray, f) -> np.ndarray:
    """``U f(λ) U^T`` of symmetric ``M (n, 3, 3)`` (``eigh``)."""
    lam, U = np.linalg.eigh(0.5 * (M + np.swapaxes(M, -1, -2)))
    return (U * f(lam)[:, None, :]) @ np.swapaxes(U, -1, -2)


def spd_sqrt(M: np.ndarray) -> np.ndarray:
    """The SPD square root of symmetric positive semi-definite ``M (n, 3, 3)``."""
    return _spd_apply(M, lambda lam: np.sqrt(np.maximum(lam, 0.0)))


def spd_log(M: np.ndarray) -> np.ndarray:
    """The matrix logarithm of SPD ``M (n, 3, 3)``."""
    return _spd_apply(M, np.log)


def spd_exp(L: np.ndarray) -> np.ndarray:
    """The matrix exponential of symmetric ``L (n, 9)`` or ``(n, 3, 3)``: SPD."""
    return _spd_apply(L.reshape(-1, 3, 3), np.exp)


def _field_maps(mesh: Mesh, A: MeshArrays, name: str) -> np.ndarray:
    """``W`` per cell from the point- or cell-data array ``name`` (module docstring)."""
    if name in mesh.point_data:
        values, per = np.asarray(mesh.point_data[name], dtype=np.float64), "point"
        rows = len(mesh.points)
    elif name in mesh.cell_data:
        values = np.concatenate([np.asarray(a, dtype=np.float64) for a in mesh.cell_data[name]])
        per, rows = "cell", mesh.num_cells
    else:
        known = sorted({*mesh.point_data, *mesh.cell_data})
        raise InputError(
            f"target field {name!r} is neither point nor cell data of the mesh"
            + (f" (it has {', '.join(known[:8])})" if known else " (it has none)")
        )
    values = values.reshape(rows, -1)
    logs = _field_logs(values, name, per)  # (rows, 9)
    if per == "cell":
        return spd_exp(logs[A.global_ids])
    return spd_exp(np.add.reduceat(logs[A.cnodes], A.cptr[:-1]) / np.diff(A.cptr)[:, None])


def _field_logs(values: np.ndarray, name: str, per: str) -> np.ndarray:
    """``log W`` ``(rows, 9)`` of sizes ``(rows, 1)`` or metric tensors ``(rows, 6 | 9)``."""
    m = values.shape[1]
    if m not in (1, 6, 9):
        raise InputError(
            f"target field {name!r} has {m} components per {per}: expected 1 (a size), "
            "6 (a symmetric metric tensor: xx, yy, zz, xy, yz, xz) or 9 (a metric tensor)"
        )
    if not np.isfinite(values).all():
        raise InputError(f"target field {name!r} has NaN or infinite values")
    if m == 1:
        if not (values > 0).all():
            raise InputError(f"target field {name!r}: sizes must be positive")
        return (np.log(values[:, 0])[:, None, None] * np.eye(3)).reshape(-1, 9)
    if m == 6:
        xx, yy, zz, xy, yz, xz = values.T
        M = np.stack([xx, xy, xz, xy, yy, yz, xz, yz, zz], axis=1).reshape(-1, 3, 3)
    else:
        M = values.reshape(-1, 3, 3)
    lam = np.linalg.eigvalsh(0.5 * (M + np.swapaxes(M, -1, -2)))
    if not (lam > 0).all():
        raise InputError(f"target field {name!r}: metric tensors must be positive definite")
    return _spd_apply(M, lambda lam: -0.5 * np.log(lam)).reshape(-1, 9)  # log M^{-1/2}


__all__ = ["TARGETS", "CellTargets", "cell_targets"]

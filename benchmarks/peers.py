"""External tools for the tet-mesh smoothing comparison: gmsh, Mmg3d and a global optimum.

The comparison runs on the unit cube ``[0, 1]^3`` meshed with tets by gmsh
(:func:`box_tet_mesh`), whose interior nodes are randomly moved
(:func:`distort`); then every tool optimizes that distorted mesh with the cube's
boundary fixed:

* :func:`gmsh_optimize`: ``gmsh.model.mesh.optimize`` (its default tet optimizer,
  ``"Netgen"``, ``"Relocate3D"``), on the same mesh regenerated inside gmsh;
* :func:`mmg_optimize`: Mmg3d (through ``mmgpy``) in optimization-only mode;
* :func:`global_optimum`: the quality ceiling, the mean tet mean ratio maximized
  over all free node coordinates at once by L-BFGS-B.

Every function returns 0-based, positively oriented tets (VTK's convention:
``dot(cross(p1 - p0, p2 - p0), p3 - p0) > 0``); lengths are in the units of the
cube (edge 1). gmsh, mmgpy and SciPy are imported only by the functions that
need them, so that this module imports without them.
"""

from __future__ import annotations

import functools
import time
from typing import Any

import numpy as np

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.testing.reference import W_INV

#: gmsh's tet optimizers in the comparison ("": its default).
GMSH_METHODS = ("", "Relocate3D", "Netgen")
#: What the report says about the peers (measured, see the functions' notes).
NOTES = [
    "- gmsh: the distorted nodes are set on the same box mesh regenerated inside gmsh; "
    "no gmsh optimizer moves a boundary node. `''` (gmsh's default) only works around "
    "tets below its quality threshold (swaps + a few relocations); `Relocate3D` only "
    "relocates interior nodes; `Netgen` also inserts and collapses nodes (its mesh is "
    "not the input's: its quality is not a smoothing result).",
    "- Mmg3d (mmgpy) with `-optim -noinsert -nosurf` (`-noswap` for node relocation only): "
    "the boundary stays bit-identical; Mmg spends a fixed ~0.2 s per call even on "
    "small meshes.",
    "- hepsmooth: `smooth_mesh` defaults (σ = 0.5, tol 1e-4), boundary fixed.",
]
#: gmsh's element type id of the 4-node tetrahedron.
GMSH_TET = 4
#: Distance (cube units) within which a node counts as lying on a cube face.
FACE_TOL = 1e-12


def gmsh_label(method: str) -> str:
    """The report's name of a gmsh optimizer run: ``gmsh optimize Relocate3D``, and gmsh's
    default tet optimizer (``""``) as ``gmsh optimize (default)``."""
    return f"gmsh optimize {method or '(default)'}"


def have(module: str) -> bool:
    """Whether ``module`` (``"gmsh"``, ``"mmgpy"``, ``"scipy"``) can be imported."""
    import importlib.util

    return importlib.util.find_spec(module) is not None


def versions() -> dict[str, str]:
    """Versions of the installed peers, for the report's machine line."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("vtk", "meshio", "pyvista", "gmsh", "mmgpy", "scipy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


# --- mesh helpers ------------------------------------------------------------------------


def signed_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Six times the signed volume of each tet, ``(M,)`` (length³).

    ``points (P, 3)``, ``tets (M, 4)`` 0-based; positive in VTK's convention.
    """
    return 6.0 * hs.volume(points[tets])


def orient(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """``tets (M, 4)`` in VTK's orientation: nodes 2 and 3 of *all* tets swapped if the
    mesh's total signed volume is negative.

    The whole mesh is flipped or kept, never single tets, so that a tangled
    (inverted) tet stays inverted and shows as invalid.
    """
    tets = np.ascontiguousarray(tets, dtype=np.int64)
    if signed_volumes(points, tets).sum() < 0:
        tets = tets[:, [0, 1, 3, 2]]
    return tets


def tet_quality(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """hepsmooth's mean ratio of each tet, ``(M,)`` (1 = regular, 0 = volume <= 0)."""
    return hs.tet_mean_ratio(points[tets])


def boundary_mask(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """``(P,)`` bool: nodes on faces that belong to one tet only (hepsmooth's boundary)."""
    mask = np.zeros(len(points), dtype=bool)
    mask[hs.Mesh(points, [hs.CellBlock("tetra", tets)]).boundary_nodes()] = True
    return mask


def on_cube_faces(points: np.ndarray, tol: float = FACE_TOL) -> np.ndarray:
    """``(P,)`` bool: a coordinate of the node is 0 or 1 within ``tol``."""
    return ((np.abs(points) <= tol) | (np.abs(points - 1.0) <= tol)).any(axis=1)


def shortest_incident_edge(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Length of the shortest tet edge at each node, ``(P,)`` (inf for unused nodes)."""
    e = tets[:, CELL_TYPES["tetra"].edges].reshape(-1, 2)
    length = np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1)
    out = np.full(len(points), np.inf)
    np.minimum.at(out, e[:, 0], length)
    np.minimum.at(out, e[:, 1], length)
    return out


# --- gmsh --------------------------------------------------------------------------------


def _gmsh_model() -> Any:
    """A fresh gmsh model (``hepsmooth.testing.gmsh_meshes.gmsh_model``), gmsh's own thread
    count kept: its optimizers are timed here as users run them."""
    from hepsmooth.testing.gmsh_meshes import gmsh_model

    return gmsh_model("hepsmooth-peers-box", one_thread=False)


def _generate_box(gmsh: Any, h: float) -> None:
    """Mesh the unit cube with tets of size ``h`` in the current (empty) model."""
    for name, value in (
        ("General.NumThreads", 1),
        ("Mesh.MaxNumThreads3D", 1),
        ("Mesh.MeshSizeMin", h),
        ("Mesh.MeshSizeMax", h),
    ):
        gmsh.option.setNumber(name, value)
    gmsh.model.occ.addBox(0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    gmsh.model.occ.synchronize()
    gmsh.model.mesh.generate(3)


def _read_tets(gmsh: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The current model's tet mesh: ``(node tags (P,), points (P, 3), tets (M, 4))``.

    Only the nodes used by tets, in gmsh's node order; tets 0-based and oriented.
    """
    tags, coords, _ = gmsh.model.mesh.getNodes()
    _, node_tags = gmsh.model.mesh.getElementsByType(GMSH_TET)
    tet_tags = np.asarray(node_tags, dtype=np.int64).reshape(-1, 4)
    tags = np.asarray(tags, dtype=np.int64)
    keep = np.isin(tags, tet_tags)
    tags, points = tags[keep], np.asarray(coords, dtype=np.float64).reshape(-1, 3)[keep]
    order = np.argsort(tags)
    tets = order[np.searchsorted(tags, tet_tags, sorter=order)]
    return tags, points, orient(points, tets)


def box_tet_mesh(h: float) -> tuple[np.ndarray, np.ndarray]:
    """The unit cube ``[0, 1]^3`` meshed with tets of size ``h`` by gmsh.

    OCC box, ``Mesh.MeshSizeMin = Mesh.MeshSizeMax = h``, gmsh's default algorithms
    (Delaunay 3D, default optimizer), one thread: the same ``h`` gives the same mesh.
    About ``5 / h³`` tets, measured with gmsh 4.15: h = 0.25: 391 tets (144 nodes),
    0.2: 734, 0.15: 1 579, 0.1: 4 979 (1 201 nodes), 0.05: 37 255; about 10^5 tets at
    h ≈ 0.037 (0.035: 110 756 tets, 20 785 nodes, 2 s to generate).

    Parameters
    ----------
    h : float
        Target edge length (cube units, the cube edge is 1).

    Returns
    -------
    points : (P, 3) float64
        Node coordinates, only nodes used by tets, in gmsh's node order.
    tets : (M, 4) int64
        0-based node ids, positively oriented (VTK's convention; gmsh's agrees).
    """
    with _gmsh_model() as gmsh:
        _generate_box(gmsh, h)
        _, points, tets = _read_tets(gmsh)
    return points, tets


@functools.lru_cache(maxsize=4)
def _reference_box(h: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`box_tet_mesh` once per ``h`` (read-only arrays), for :func:`gmsh_optimize`."""
    points, tets = box_tet_mesh(h)
    points.flags.writeable = False
    tets.flags.writeable = False
    return points, tets


def _check_same_box(h: float, points: np.ndarray, tets: np.ndarray) -> None:
    ref_points, ref_tets = _reference_box(h)
    if not (np.array_equal(points, ref_points) and np.array_equal(tets, ref_tets)):
        raise RuntimeError(
            f"gmsh regenerated a different box mesh for h = {h} ({len(points)} nodes, "
            f"{len(tets)} tets; box_tet_mesh gave {len(ref_points)} nodes, {len(ref_tets)} "
            "tets, or other coordinates): the distorted points cannot be mapped onto it"
        )


def _set_interior_nodes(gmsh: Any, tags: np.ndarray, points: np.ndarray) -> int:
    """Move the nodes classified on the volume (not on the cube's surface) to ``points``."""
    inner = np.asarray(gmsh.model.mesh.getNodes(3, -1)[0], dtype=np.int64)
    order = np.argsort(tags)
    rows = order[np.searchsorted(tags, inner, sorter=order)]
    for tag, xyz in zip(inner.tolist(), points[rows].tolist(), strict=True):
        gmsh.model.mesh.setNode(tag, xyz, [])
    return len(inner)


def gmsh_optimize(
    h: float, points: np.ndarray, method: str, niter: int = 1
) -> tuple[np.ndarray, np.ndarray, float]:
    """Optimize the distorted box mesh ``points`` with ``gmsh.model.mesh.optimize``.

    The box is regenerated in gmsh with :func:`box_tet_mesh`'s settings and checked
    to be the same mesh (node coordinates and tets, else ``RuntimeError``); the nodes
    classified on the volume get the coordinates ``points``; only
    ``optimize(method, niter=niter)`` is timed.

    Parameters
    ----------
    h : float
        The ``h`` of :func:`box_tet_mesh` that gave the undistorted mesh.
    points : (P, 3) float64
        Distorted coordinates of that mesh's nodes (its boundary unchanged).
    method : str
        gmsh optimizer: ``""``, ``"Netgen"``, ``"Relocate3D"`` (any name gmsh takes).
    niter : int
        gmsh's ``niter`` (passes of the optimizer).

    Returns
    -------
    points : (P', 3) float64
        The nodes of the optimized tets, in gmsh's node order (``P' != P`` when
        Netgen inserted or removed nodes).
    tets : (M', 4) int64
        gmsh's tets after optimization, 0-based, compact, VTK orientation.
    seconds : float
        Wall time of the ``optimize`` call only.

    Notes
    -----
    Measured with gmsh 4.15.2 on the h = 0.1 box (1 201 nodes, 464 of them interior,
    4 979 tets) after ``distort(amount=0.5, seed=0)``; no method moves or removes a
    boundary node (all 737 nodes on the cube's faces come back bit-identical):

    * ``""``, gmsh's own tet optimizer, works only around tets below
      ``Mesh.OptimizeThreshold`` (0.3 in gmsh's gamma): swaps and a few relocations.
      63 interior nodes moved, 4 979 -> 4 914 tets, same nodes.
    * ``"Netgen"``, Netgen's optimizer, swaps, smooths *and* inserts/collapses nodes:
      388 nodes at new positions, 1 201 -> 1 125 nodes and 4 254 tets (h = 0.05:
      7 434 -> 5 968 nodes; h = 0.25: 144 -> 173). It may print ``BFGS update
      error2`` to stdout.
    * ``"Relocate3D"`` only relocates interior nodes (448 of 464 moved); the tets
      stay the same.

    ``niter`` changed nothing for ``""`` and ``"Netgen"``; ``"Relocate3D"`` with
    ``niter = 3`` ends slightly better than with 1.
    """
    points = np.asarray(points, dtype=np.float64)
    with _gmsh_model() as gmsh:
        _generate_box(gmsh, h)
        tags, start, tets = _read_tets(gmsh)
        _check_same_box(h, start, tets)
        if points.shape != start.shape:
            raise ValueError(f"points must have shape {start.shape}, got {points.shape}")
        _set_interior_nodes(gmsh, tags, points)
        t0 = time.perf_counter()
        gmsh.model.mesh.optimize(method, niter=niter)
        seconds = time.perf_counter() - t0
        _, out_points, out_tets = _read_tets(gmsh)
    return out_points, out_tets, seconds


# --- Mmg3d -------------------------------------------------------------------------------


def mmg_optimize(
    points: np.ndarray, tets: np.ndarray, *, swaps: bool
) -> tuple[np.ndarray, np.ndarray, float]:
    """Optimize a tet mesh with Mmg3d (``mmgpy``) in optimization-only mode.

    ``remesh(optim=1, noinsert=1, noswap=not swaps, nosurf=1, verbose=-1)``: node
    relocation (and edge/face swaps if ``swaps``), no insertion or collapse, no
    surface changes. Only the ``remesh`` call is timed.

    Parameters
    ----------
    points : (P, 3) float64
        Node coordinates.
    tets : (M, 4) int
        0-based node ids (mmgpy converts to Mmg's 1-based ids), positively oriented.
    swaps : bool
        Allow Mmg's edge/face swaps (the tets change) or only relocate nodes.

    Returns
    -------
    points : (P', 3) float64
        Mmg's nodes after optimization.
    tets : (M', 4) int64
        Mmg's tets, 0-based, VTK orientation.
    seconds : float
        Wall time of the ``remesh`` call only.

    Notes
    -----
    Measured with mmgpy 0.17.1 (Mmg 5.8.0). No boundary triangles need to be given:
    Mmg builds the boundary from the tets and finds the cube's edges (ridges) and
    corners itself. With ``nosurf`` the boundary nodes come back bit-identical;
    without it Mmg slides some along the faces (17 of 737 at h = 0.1). The nodes
    keep their number and order in every measured case (h = 0.25 to 0.05);
    ``swaps=False`` returns the input's tets, ``swaps=True`` changes them (h = 0.1:
    4 979 -> 4 795 tets). Mmg spends a fixed ~0.2 s per call (its own timer, in
    its meshing phase, even for 391 tets), which dominates small meshes.
    """
    import mmgpy

    mesh = mmgpy.MmgMesh3D(
        np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(tets, np.int32)
    )
    t0 = time.perf_counter()
    mesh.remesh(optim=1, noinsert=1, noswap=int(not swaps), nosurf=1, verbose=-1)
    seconds = time.perf_counter() - t0
    out_points = np.asarray(mesh.get_vertices(), dtype=np.float64)
    out_tets = orient(out_points, np.asarray(mesh.get_tetrahedra(), dtype=np.int64))
    return out_points, out_tets, seconds


# --- distortion --------------------------------------------------------------------------


def distort(points: np.ndarray, tets: np.ndarray, amount: float, seed: int) -> np.ndarray:
    """Randomly moved interior nodes of a valid tet mesh, the mesh kept valid.

    ``hepsmooth.generate.distort_interior`` (the distortion of the honeycomb samples)
    with each node's move bounded by ``amount ×`` its shortest incident edge: uniform
    in that ball, re-drawn, then halved, then dropped where a tet became invalid.

    Parameters
    ----------
    points : (P, 3) float64
        Node coordinates of a valid mesh (not modified).
    tets : (M, 4) int
        0-based, positively oriented tets.
    amount : float
        Displacement bound as a fraction of the shortest incident edge (0.5: strong).
    seed : int
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    (P, 3) float64
        New coordinates; boundary nodes bit-identical to ``points``.
    """
    from hepsmooth.mesh.generate import distort_interior

    points = np.asarray(points, dtype=np.float64)
    mesh = hs.Mesh(points, [hs.CellBlock("tetra", np.asarray(tets, dtype=np.int64))])
    edge = shortest_incident_edge(points, mesh.blocks[0].cells)
    return distort_interior(mesh, amount, seed=seed, edge=edge).points


# --- the global optimum ------------------------------------------------------------------


def _edge_matrices(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """``D = [x1 - x0, x2 - x0, x3 - x0]`` (columns) of each tet, ``(M, 3, 3)``."""
    p = points[tets]
    return (p[:, 1:] - p[:, :1]).transpose(0, 2, 1)


def _cofactors(S: np.ndarray) -> np.ndarray:
    """``d det(S) / dS = det(S) S^{-T}`` of ``(M, 3, 3)`` matrices, without inverting."""
    c0, c1, c2 = S[:, :, 0], S[:, :, 1], S[:, :, 2]
    return np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], axis=2)


def _signed_q(S: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Signed mean ratio of ``S = D W^{-1}`` and its pieces ``(q, det, |S|_F², cof)``."""
    cof = _cofactors(S)
    det = np.einsum("mij,mij->m", S[:, :, :1], cof[:, :, :1])
    fro2 = np.einsum("mij,mij->m", S, S)
    q = 3.0 * np.sign(det) * np.abs(det) ** (2.0 / 3.0) / fro2
    return q, det, fro2, cof


def signed_mean_ratio(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """``q = 3 sign(det S) |det S|^(2/3) / |S|_F²`` per tet, ``(M,)``, ``S = D W^{-1}``.

    ``D``: the tet's edge matrix, ``W``: the regular tet's. Equals
    :func:`hepsmooth.tet_mean_ratio` for positive tets and is negative (not 0) for
    inverted ones, so that an objective built on it is defined everywhere.
    """
    return _signed_q(_edge_matrices(points, tets) @ W_INV)[0]


def mean_quality_and_gradient(points: np.ndarray, tets: np.ndarray) -> tuple[float, np.ndarray]:
    """Mean of :func:`signed_mean_ratio` over the tets and its gradient w.r.t. ``points``.

    ``dq/dS = 2 (|det S|^(-1/3) cof(S) - q S) / |S|_F²`` (``= q ((2/3) S^{-T} - 2 S /
    |S|_F²)``), ``dq/dD = dq/dS W^{-T}``, scattered to the nodes.

    Returns
    -------
    mean : float
        Mean signed mean ratio (dimensionless).
    gradient : (P, 3) float64
        Its derivative w.r.t. each node coordinate (1 / length).
    """
    S = _edge_matrices(points, tets) @ W_INV
    q, det, fro2, cof = _signed_q(S)
    scale = np.maximum(np.abs(det), np.finfo(float).tiny) ** (-1.0 / 3.0)
    dS = 2.0 * (scale[:, None, None] * cof - q[:, None, None] * S) / fro2[:, None, None]
    dD = dS @ W_INV.T  # (M, 3, 3): column k is the derivative w.r.t. node k + 1
    per_node = np.concatenate([-dD.sum(axis=2, keepdims=True), dD], axis=2).transpose(0, 2, 1)
    grad = np.stack(
        [np.bincount(tets.ravel(), per_node[:, :, c].ravel(), len(points)) for c in range(3)],
        axis=1,
    )
    return float(q.mean()), grad / len(tets)


def global_optimum(
    points: np.ndarray,
    tets: np.ndarray,
    free: np.ndarray,
    *,
    max_iter: int = 10_000,
    gtol: float = 1e-9,
) -> tuple[np.ndarray, dict[str, Any]]:
    """The mean-quality ceiling: the mean tet mean ratio maximized over the free nodes.

    SciPy's L-BFGS-B minimizes ``-mean(q)`` (:func:`mean_quality_and_gradient`,
    analytic gradient) over the coordinates of the ``free`` nodes, all at once;
    fixed nodes stay bit-identical. It finds a local maximum near the start (on the
    distorted h = 0.1 box the same one, to 1e-9, from the distorted, the GETMe-smoothed
    and the undistorted mesh). SciPy's ``ftol`` is 0, so ``gtol`` (or ``max_iter``)
    decides when it stops.

    Parameters
    ----------
    points : (P, 3) float64
        Start coordinates (a valid mesh).
    tets : (M, 4) int
        0-based, positively oriented tets.
    free : (P,) bool
        Nodes that may move.
    max_iter : int
        L-BFGS-B iteration limit.
    gtol : float
        L-BFGS-B's projected-gradient tolerance (on ``-mean(q)``, 1 / length).

    Returns
    -------
    points : (P, 3) float64
        Optimized coordinates.
    info : dict
        ``seconds`` (wall time), ``history`` (``(seconds, mean q)`` after each
        iteration), ``iterations``, ``evaluations`` (objective and
        gradient), ``message`` (SciPy's), ``mean`` and ``min`` (hepsmooth's mean
        ratio of the result).
    """
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    points = np.array(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    free = np.asarray(free, dtype=bool)

    last = [np.nan]
    history: list[tuple[float, float]] = []

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        points[free] = x.reshape(-1, 3)
        last[0], grad = mean_quality_and_gradient(points, tets)
        return -last[0], -grad[free].ravel()

    def callback(_x: np.ndarray) -> None:  # the last evaluation is the accepted iterate
        history.append((time.perf_counter() - t0, last[0]))

    res = minimize(
        objective,
        points[free].ravel(),
        jac=True,
        method="L-BFGS-B",
        callback=callback,
        options={"maxiter": max_iter, "maxfun": 10 * max_iter, "gtol": gtol, "ftol": 0.0},
    )
    points[free] = res.x.reshape(-1, 3)
    seconds = time.perf_counter() - t0
    q = tet_quality(points, tets)
    info = {
        "seconds": seconds,
        "history": history,
        "iterations": int(res.nit),
        "evaluations": int(res.nfev),
        "message": str(res.message),
        "mean": float(q.mean()),
        "min": float(q.min()),
    }
    return points, info

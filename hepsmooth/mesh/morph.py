"""Mesh morphing: a displacement of some nodes spread to the others, then untangled and
smoothed (docs/spec.md §4.9).

The job behind most tangled meshes: a shape change (FFD, adjoint shape optimisation, FSI,
ALE) moves the boundary, and the interior must follow without remeshing. The given
displacement ``d (P, 3)`` is *prescribed* at the held nodes (boundary, interfaces, tagged
and fixed nodes, as the run's node options say) and at every node where it is not zero;
the other nodes get its **harmonic extension**: the solution of the graph Laplace equation
``Σ_{j ~ i} (u_j - u_i) = 0`` over the mesh edges, with ``u = d`` at the prescribed nodes
(uniform edge weights; solved by conjugate gradients). In ``steps`` increments, each adds
``u / steps`` to the current nodes and runs the untangling phase and the method; the
prescribed nodes end bit-identical to ``x + d`` (they are held while smoothing).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError
from .arrays import mesh_arrays
from .constraints import node_roles
from .model import Mesh
from .options import NodePolicy

#: Conjugate-gradient tolerance of the harmonic extension (relative residual).
CG_RTOL = 1e-10


def displacement_of(mesh: Mesh, displace: Any) -> np.ndarray:
    """The displacement ``(P, 3)`` float64 from a point-data array name or an array; NaN
    (absent) entries count as zero."""
    if isinstance(displace, str):
        if displace not in mesh.point_data:
            known = ", ".join(sorted(mesh.point_data)) or "none"
            raise InputError(f"displace: no point-data array {displace!r} (the mesh has {known})")
        displace = mesh.point_data[displace]
    d = np.asarray(displace, dtype=np.float64)
    if d.shape != (mesh.num_points, 3):
        raise InputError(
            f"displace must have shape ({mesh.num_points}, 3) (a vector per node), got {d.shape}"
        )
    d = np.where(np.isnan(d), 0.0, d)
    if not np.isfinite(d).all():
        raise InputError("displace holds infinite values")
    return d


def harmonic_extension(neighbours: tuple, prescribed: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``u (P, 3)``: ``d`` at the ``prescribed (P,) bool`` nodes, the graph-harmonic
    extension of it at the others (module docstring). ``neighbours``: ``(nn_ptr, nn_idx)``,
    the edge neighbours (``MeshArrays.neighbours``). A node group without a prescribed node
    (an island) keeps 0."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import cg

    nn_ptr, nn_idx = neighbours
    P = len(prescribed)
    rows = np.repeat(np.arange(P), np.diff(nn_ptr))
    adjacency = sp.csr_matrix((np.ones(len(nn_idx)), (rows, nn_idx)), shape=(P, P))
    u = np.where(prescribed[:, None], d, 0.0)
    unknown = np.flatnonzero(~prescribed & (np.diff(nn_ptr) > 0))
    if not len(unknown):
        return u
    known = np.flatnonzero(prescribed)
    degree = np.diff(nn_ptr).astype(np.float64)
    L = sp.diags(degree[unknown]) - adjacency[unknown][:, unknown]  # SPD where connected
    rhs = adjacency[unknown][:, known] @ d[known]
    inv_diag = sp.diags(1.0 / degree[unknown])
    for axis in range(3):
        if not rhs[:, axis].any():
            continue
        x, _ = cg(L, rhs[:, axis], rtol=CG_RTOL, atol=0.0, M=inv_diag, maxiter=10 * len(unknown))
        u[unknown, axis] = x
    return u


def morph(mesh: Mesh, displace: Any, steps: int, policy: NodePolicy, smooth) -> tuple:
    """Apply ``displace`` in ``steps`` increments, each untangled and smoothed by
    ``smooth(mesh, hold=...)`` (``smooth_mesh`` with the caller's options; ``policy``: its
    node policy). Returns the last ``(mesh, MeshInfo)``, its ``morph`` entry filled in."""
    d = displacement_of(mesh, displace)
    A = mesh_arrays(mesh)
    keywords = policy.roles_keywords() | {"layers": "free"}  # layers: found by each run
    roles = node_roles(mesh, measured=A.global_ids, **keywords)
    if roles.slider is not None:
        raise InputError(
            "displace moves the boundary: sliding nodes would slide on the input's surface, "
            "not the displaced one; morph with boundary='hold' (or 'free') and held interfaces"
        )
    prescribed = roles.fixed | np.any(d != 0.0, axis=1)
    u = harmonic_extension(A.neighbours, prescribed, d)
    x0 = mesh.points.astype(np.float64)
    current, info, invalid = mesh, None, []
    for k in range(1, steps + 1):
        P = current.points.astype(np.float64) + u / steps
        P[prescribed] = x0[prescribed] + d[prescribed] * (k / steps)
        moved = current.with_points(P.astype(mesh.points.dtype))
        current, info = smooth(moved, hold=prescribed)
        invalid.append(info.untangle.invalid_before)
        if info.untangle.invalid_after:
            break
    info.morph = {
        "steps": steps,
        "steps_done": len(invalid),
        "prescribed_nodes": int(prescribed.sum()),
        "extended_nodes": int((~prescribed).sum()),
        "max_displacement": float(np.linalg.norm(d, axis=1).max()) if len(d) else 0.0,
        "invalid_after_displacement": invalid,
    }
    return current, info

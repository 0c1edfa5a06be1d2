"""Plain-NumPy reference of the finite-volume metrics (docs/spec.md §9.3; the tests' oracle
for ``hepsmooth.kernels.metrics.finite_volume``).

Written from OpenFOAM's loops (OpenFOAM-dev ``face::areaAndCentre``,
``primitiveMesh::makeCellCentresAndVols``, ``src/meshCheck``), not from the kernels: faces
vectorised by size, the cell sums as OpenFOAM forms them (a loop over owners, then one
over neighbours, here ``np.add.at``), the per-cell extremes with ``np.minimum.at`` /
``np.maximum.at`` over the same two loops. Float64 throughout (or float32 with
``dtype``); clarity over speed.
"""

from __future__ import annotations

import numpy as np

from ..mesh.facetable import FaceTable

#: OpenFOAM's guards ``rootVSmall`` and ``vSmall`` (``doubleScalar.H``, ``floatScalar.H``).
GUARDS = {np.dtype(np.float64): (1e-150, 1e-300), np.dtype(np.float32): (1e-18, 1e-37)}
ROOT_VSMALL, VSMALL = GUARDS[np.dtype(np.float64)]


def face_centres_areas(points: np.ndarray, t: FaceTable) -> tuple[np.ndarray, np.ndarray]:
    """``(centres (F, 3), area vectors (F, 3))``: ``face::areaAndCentre``."""
    F = t.num_faces
    centre = np.zeros((F, 3), points.dtype)
    area = np.zeros((F, 3), points.dtype)
    sizes = t.sizes()
    for s in np.unique(sizes):
        faces = np.flatnonzero(sizes == s)
        x = points[t.nodes[t.offsets[faces, None] + np.arange(s)]]  # (n, s, 3)
        if s == 3:
            area[faces] = 0.5 * np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
            centre[faces] = (x[:, 0] + x[:, 1] + x[:, 2]) / 3.0
            continue
        avg = x.mean(axis=1)
        nxt = np.roll(x, -1, axis=1)
        a = np.cross(nxt - x, avg[:, None] - x)  # (n, s, 3)
        sum_a = a.sum(axis=1)
        mag = np.linalg.norm(sum_a, axis=1)
        hat = np.zeros_like(sum_a)
        ok = mag > VSMALL
        hat[ok] = sum_a[ok] / mag[ok, None]
        an = np.einsum("nsk,nk->ns", a, hat)
        c = x + nxt + avg[:, None]
        sum_an = an.sum(axis=1)
        sum_anc = np.einsum("ns,nsk->nk", an, c)
        area[faces] = 0.5 * sum_a
        good = sum_an > VSMALL
        out = avg.copy()
        out[good] = sum_anc[good] / (3.0 * sum_an[good, None])
        centre[faces] = out
    return centre, area


def cell_centres_volumes(
    t: FaceTable, fc: np.ndarray, fa: np.ndarray, num_cells: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(centres (C, 3), volumes (C,))``: ``primitiveMesh::makeCellCentresAndVols``
    (NaN for cells without faces)."""
    own, inner = t.owner, t.neighbour >= 0
    nei = t.neighbour[inner]
    est = np.zeros((num_cells, 3), fc.dtype)
    n = np.zeros(num_cells, np.int64)
    np.add.at(est, own, fc)
    np.add.at(n, own, 1)
    np.add.at(est, nei, fc[inner])
    np.add.at(n, nei, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        est /= n[:, None]
    ctr = np.zeros((num_cells, 3), fc.dtype)
    vol = np.zeros(num_cells, fc.dtype)
    pyr3 = np.einsum("fk,fk->f", fa, fc - est[own])
    np.add.at(ctr, own, pyr3[:, None] * (0.75 * fc + 0.25 * est[own]))
    np.add.at(vol, own, pyr3)
    pyr3 = np.einsum("fk,fk->f", fa[inner], est[nei] - fc[inner])
    np.add.at(ctr, nei, pyr3[:, None] * (0.75 * fc[inner] + 0.25 * est[nei]))
    np.add.at(vol, nei, pyr3)
    big = np.abs(vol) > VSMALL
    ctr[big] /= vol[big, None]
    ctr[~big] = est[~big]
    vol /= 3.0
    vol[n == 0] = np.nan
    ctr[n == 0] = np.nan
    return ctr, vol


def _cos(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("fk,fk->f", a, b) / (
        np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) + ROOT_VSMALL
    )


def _skewness(points, t, fc, fa, cc) -> np.ndarray:
    """``meshCheck::faceSkewness`` (internal) and ``boundaryFaceSkewness``, every face."""
    own, nb = t.owner, t.neighbour
    inner = nb >= 0
    cpf = fc - cc[own]
    d = np.empty_like(cpf)
    d[inner] = cc[nb[inner]] - cc[own[inner]]
    normal = fa[~inner] / (np.linalg.norm(fa[~inner], axis=1)[:, None] + ROOT_VSMALL)
    d[~inner] = normal * np.einsum("fk,fk->f", normal, cpf[~inner])[:, None]
    ratio = np.einsum("fk,fk->f", fa, cpf) / (np.einsum("fk,fk->f", fa, d) + ROOT_VSMALL)
    sv = cpf - ratio[:, None] * d
    mag_sv = np.linalg.norm(sv, axis=1)
    hat = sv / (mag_sv[:, None] + ROOT_VSMALL)
    fd = np.where(inner, 0.2, 0.4) * np.linalg.norm(d, axis=1) + ROOT_VSMALL
    face = np.repeat(np.arange(t.num_faces), t.sizes())
    reach = np.abs(np.einsum("rk,rk->r", hat[face], points[t.nodes] - fc[face]))
    np.maximum.at(fd, face, reach)
    return mag_sv / fd


def _det3(m: np.ndarray) -> np.ndarray:
    return np.linalg.det(m) if len(m) else np.zeros(0)


def fv_reference(
    points: np.ndarray, t: FaceTable, num_cells: int, dtype=np.float64
) -> dict[str, np.ndarray]:
    """Every finite-volume value of every cell, and the geometry: a dict with the fields
    of ``kernels.metrics.finite_volume.CellValues`` (``non_orthogonality`` ...
    ``orthogonal_quality``, ``(num_cells,)``) and ``face_centres``, ``face_areas``,
    ``cell_centres``, ``cell_volumes``. NaN for cells without faces."""
    global ROOT_VSMALL, VSMALL
    ROOT_VSMALL, VSMALL = GUARDS[np.dtype(dtype)]
    try:
        return _reference(np.asarray(points, dtype=dtype), t, num_cells, dtype)
    finally:
        ROOT_VSMALL, VSMALL = GUARDS[np.dtype(np.float64)]


def _reference(P, t, num_cells, dtype):
    fc, fa = face_centres_areas(P, t)
    cc, vol = cell_centres_volumes(t, fc, fa, num_cells)
    own, nb = t.owner, t.neighbour
    inner = nb >= 0
    nei = nb[inner]
    C = num_cells
    held = np.zeros(C, bool)
    held[own] = True
    held[nei] = True

    def lowest(own_values, nei_values):
        out = np.full(C, np.inf, dtype)
        np.minimum.at(out, own, own_values)
        np.minimum.at(out, nei, nei_values)
        return out

    # non-orthogonality: d vs S on internal faces, (x_f - C_P) vs S on boundary faces
    cos_owner = _cos(fa, fc - cc[own])
    cos_d = _cos(fa[inner], cc[nei] - cc[own[inner]])
    cos_face = cos_owner.copy()
    cos_face[inner] = cos_d
    worst = lowest(cos_face, cos_d)
    non_ortho = np.degrees(np.arccos(np.clip(worst, -1.0, 1.0)))
    worst_in = np.full(C, np.inf, dtype)
    np.minimum.at(worst_in, own[inner], cos_d)
    np.minimum.at(worst_in, nei, cos_d)
    non_ortho_in = np.degrees(np.arccos(np.clip(worst_in, -1.0, 1.0)))
    non_ortho_in[~np.isfinite(worst_in)] = np.nan

    skew = _skewness(P, t, fc, fa, cc)
    sk_in = np.full(C, -np.inf, dtype)
    np.maximum.at(sk_in, own[inner], skew[inner])
    np.maximum.at(sk_in, nei, skew[inner])
    sk_bd = np.full(C, -np.inf, dtype)
    np.maximum.at(sk_bd, own[~inner], skew[~inner])
    skewness = np.maximum(sk_in, sk_bd)

    # face pyramids: facePyramidVolume, each towards its own cell (positive when valid)
    pyr_own = np.einsum("fk,fk->f", fa, fc - cc[own]) / 3.0
    pyr_nei = np.einsum("fk,fk->f", fa[inner], cc[nei] - fc[inner]) / 3.0
    pyramid = lowest(pyr_own, pyr_nei)

    # orthogonal quality (Fluent): A outward from the cell, f to the face, c to the neighbour
    oq_own = cos_owner.copy()
    oq_own[inner] = np.minimum(cos_owner[inner], cos_d)
    cos_nei = _cos(fa[inner], cc[nei] - fc[inner])
    oq = lowest(oq_own, np.minimum(cos_nei, cos_d))

    # checkMesh's cellDeterminant: internal faces only, S / mean |S|
    mag = np.linalg.norm(fa, axis=1)
    n_in = np.bincount(own[inner], minlength=C) + np.bincount(nei, minlength=C)
    area_in = np.bincount(own[inner], mag[inner], C) + np.bincount(nei, mag[inner], C)
    outer = np.einsum("fi,fj->fij", fa, fa)
    tensor = np.zeros((C, 3, 3), dtype)
    np.add.at(tensor, own[inner], outer[inner])
    np.add.at(tensor, nei, outer[inner])
    with np.errstate(invalid="ignore", divide="ignore"):
        avg = area_in / n_in
        det = np.abs(_det3(tensor / (avg * avg)[:, None, None]))
    det[n_in == 0] = 0.0

    # snappyHexMesh's checkCellDeterminant: all faces, 27 det(sum S S^T/|S| / sum |S|)
    weighted = outer / (mag + VSMALL)[:, None, None]
    tensor = np.zeros((C, 3, 3), dtype)
    np.add.at(tensor, own, weighted)
    np.add.at(tensor, nei, weighted[inner])
    area_all = np.bincount(own, mag, C) + np.bincount(nei, mag[inner], C)
    snappy = 27.0 * _det3(tensor / (area_all + VSMALL)[:, None, None])

    # cellClosedness: sums of |S| by component
    closed = np.zeros((C, 3), dtype)
    np.add.at(closed, own, np.abs(fa))
    np.add.at(closed, nei, np.abs(fa[inner]))
    ratio = closed.max(axis=1) / (closed.min(axis=1) + ROOT_VSMALL)
    v = np.maximum(ROOT_VSMALL, vol)
    aspect = np.maximum(ratio, closed.sum(axis=1) / 6.0 / v ** (2.0 / 3.0))

    out = {
        "non_orthogonality": non_ortho,
        "internal_non_orthogonality": non_ortho_in,
        "skewness": skewness,
        "internal_skewness": np.where(np.isfinite(sk_in), sk_in, np.nan),
        "boundary_skewness": np.where(np.isfinite(sk_bd), sk_bd, np.nan),
        "face_pyramid": pyramid,
        "determinant": det,
        "snappy_determinant": snappy,
        "aspect_ratio": aspect,
        "orthogonal_quality": oq,
    }
    for k in out:
        out[k] = np.where(held, out[k], np.nan).astype(dtype)
    out.update(face_centres=fc, face_areas=fa, cell_centres=cc, cell_volumes=vol)
    return out


__all__ = ["cell_centres_volumes", "face_centres_areas", "fv_reference"]

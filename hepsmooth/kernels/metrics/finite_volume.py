"""Finite-volume quality metrics of any cell, general polyhedra included (docs/spec.md §9.3).

The geometry and the checks of OpenFOAM's ``checkMesh`` (OpenFOAM-dev:
``face::areaAndCentre`` in ``src/OpenFOAM/meshes/meshShapes/face/faceTemplates.C``,
``primitiveMesh::makeCellCentresAndVols`` in ``primitiveMeshCellCentresAndVols.C``, and
``meshCheck`` in ``src/meshCheck/primitiveMeshCheck/primitiveMeshCheck.C`` and
``polyMeshCheck/polyMeshCheckQuality.C``) and Fluent's orthogonal quality, over a face
table (every face once, outward from its owner; internal faces first). Four kernels, each
parallel over faces or over cells, each writing its own rows only:

1. :func:`face_geometry`: face centres and area vectors.
2. :func:`cell_geometry`: cell centres and volumes, over the cell -> face CSR.
3. :func:`face_values`: per face, the cosines, skewness and the two pyramid volumes.
4. :func:`cell_values`: per cell, the reductions over its faces (CSR gather, no scatter).

Arrays are float32 or float64 (every accumulator in the points' type); the tables are
NamedTuples read by name. OpenFOAM's guards (``vSmall``, ``rootVSmall``) are
:func:`vsmall` and :func:`root_vsmall` in the data's precision.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from ..floatmath import like
from ..jit import IJIT, JIT, PJIT


class Faces(NamedTuple):
    """A face table (``hepsmooth.mesh.facetable.FaceTable``): face ``f`` is
    ``nodes[offsets[f]:offsets[f+1]]``, outward from ``owner[f]``; ``neighbour[f] == -1``
    on a boundary face. int64, C-contiguous."""

    offsets: np.ndarray
    nodes: np.ndarray
    owner: np.ndarray
    neighbour: np.ndarray


class CellFaces(NamedTuple):
    """The faces of each cell, a CSR: cell ``c`` holds ``refs[ptr[c]:ptr[c+1]]``, each
    ``f`` where ``c`` owns face ``f`` and ``-(f + 1)`` where ``c`` is its neighbour."""

    ptr: np.ndarray
    refs: np.ndarray


class FaceGeometry(NamedTuple):
    """``centre (F, 3)`` and area vector ``area (F, 3)`` (outward from the owner)."""

    centre: np.ndarray
    area: np.ndarray


class CellGeometry(NamedTuple):
    """``centre (C, 3)`` and signed ``volume (C,)``."""

    centre: np.ndarray
    volume: np.ndarray


class FaceValues(NamedTuple):
    """Per face, ``(F,)`` each. ``cos_d``: cos(d, S) with ``d = C_N - C_P`` (internal faces;
    NaN on boundary faces); ``cos_owner``: cos(S, face centre - C_P); ``cos_neighbour``:
    cos(S, C_N - face centre) (NaN on boundary faces); ``skewness``: OpenFOAM's
    ``faceSkewness`` (internal) or ``boundaryFaceSkewness``; ``pyramid_owner``:
    S·(face centre - C_P)/3, ``pyramid_neighbour``: S·(C_N - face centre)/3 (NaN on
    boundary faces): positive when the face is outward from the cell."""

    cos_d: np.ndarray
    cos_owner: np.ndarray
    cos_neighbour: np.ndarray
    skewness: np.ndarray
    pyramid_owner: np.ndarray
    pyramid_neighbour: np.ndarray


class CellValues(NamedTuple):
    """Per cell, ``(C,)`` each; NaN for a cell without faces (docs/spec.md §9.3)."""

    non_orthogonality: np.ndarray
    """Degrees: the largest angle over the cell's faces."""
    internal_non_orthogonality: np.ndarray
    """Degrees: the largest over its internal faces (NaN if none)."""
    skewness: np.ndarray
    """Largest face skewness over all the cell's faces."""
    internal_skewness: np.ndarray
    """Largest over its internal faces (NaN if none)."""
    boundary_skewness: np.ndarray
    """Largest over its boundary faces (NaN if none)."""
    face_pyramid: np.ndarray
    """Smallest face-pyramid volume towards the cell centre (length³)."""
    determinant: np.ndarray
    """checkMesh's cell determinant (internal faces; 8 for a cube inside a mesh)."""
    snappy_determinant: np.ndarray
    """snappyHexMesh's cell determinant (all faces; 1 for a cube)."""
    aspect_ratio: np.ndarray
    """checkMesh's cell aspect ratio (cellClosedness)."""
    orthogonal_quality: np.ndarray
    """Fluent's orthogonal quality (1 best, 0 worst, negative: inverted)."""


def root_vsmall(x):
    """OpenFOAM's ``rootVSmall`` in the precision of ``x``: 1e-150 (double), 1e-18 (float)."""
    return 1e-18 if isinstance(x, np.float32) else 1e-150


def vsmall(x):
    """OpenFOAM's ``vSmall`` in the precision of ``x``: 1e-300 (double), 1e-37 (float)."""
    return 1e-37 if isinstance(x, np.float32) else 1e-300


@overload(root_vsmall, inline="always")
def _root_vsmall(x):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        return lambda x: np.float32(1e-18)
    return lambda x: np.float64(1e-150)


@overload(vsmall, inline="always")
def _vsmall(x):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        return lambda x: np.float32(1e-37)
    return lambda x: np.float64(1e-300)


def zero(a):
    """0 in the float type of the array ``a`` (without reading it: it may be empty)."""
    return a.dtype.type(0)


@overload(zero, inline="always")
def _zero(a):
    if isinstance(a, types.Array) and a.dtype == types.float32:
        return lambda a: np.float32(0.0)
    return lambda a: np.float64(0.0)


@njit(**IJIT)
def _face_of(r):
    """``(face, owned)`` of a :class:`CellFaces` reference."""
    if r >= 0:
        return r, True
    return -r - 1, False


@njit(**JIT)
def _face_geometry(P, OFF, NOD, f):
    """``(centre, area)`` of face ``f`` as two 3-tuples (:func:`face_geometry`)."""
    z = zero(P)
    half, third = like(z, 0.5), like(z, 1.0 / 3.0)
    s0, s1 = OFF[f], OFF[f + 1]
    if s1 - s0 == 3:
        a, b, c = NOD[s0], NOD[s0 + 1], NOD[s0 + 2]
        ux, uy, uz = P[b, 0] - P[a, 0], P[b, 1] - P[a, 1], P[b, 2] - P[a, 2]
        vx, vy, vz = P[c, 0] - P[a, 0], P[c, 1] - P[a, 1], P[c, 2] - P[a, 2]
        centre = (
            third * (P[a, 0] + P[b, 0] + P[c, 0]),
            third * (P[a, 1] + P[b, 1] + P[c, 1]),
            third * (P[a, 2] + P[b, 2] + P[c, 2]),
        )
        area = (half * (uy * vz - uz * vy), half * (uz * vx - ux * vz), half * (ux * vy - uy * vx))
        return centre, area
    gx, gy, gz = z, z, z
    for r in range(s0, s1):
        q = NOD[r]
        gx += P[q, 0]
        gy += P[q, 1]
        gz += P[q, 2]
    inv = like(z, 1.0) / (s1 - s0)
    gx, gy, gz = gx * inv, gy * inv, gz * inv
    sx, sy, sz = z, z, z
    for r in range(s0, s1):
        p, n = NOD[r], NOD[r + 1 if r + 1 < s1 else s0]
        ex, ey, ez = P[n, 0] - P[p, 0], P[n, 1] - P[p, 1], P[n, 2] - P[p, 2]
        hx, hy, hz = gx - P[p, 0], gy - P[p, 1], gz - P[p, 2]
        sx += ey * hz - ez * hy
        sy += ez * hx - ex * hz
        sz += ex * hy - ey * hx
    mag = math.sqrt(sx * sx + sy * sy + sz * sz)
    nx, ny, nz = z, z, z
    if mag > vsmall(z):  # OpenFOAM's normalised(): zero below vSmall
        nx, ny, nz = sx / mag, sy / mag, sz / mag
    san, cx, cy, cz = z, z, z, z
    for r in range(s0, s1):
        p, n = NOD[r], NOD[r + 1 if r + 1 < s1 else s0]
        ex, ey, ez = P[n, 0] - P[p, 0], P[n, 1] - P[p, 1], P[n, 2] - P[p, 2]
        hx, hy, hz = gx - P[p, 0], gy - P[p, 1], gz - P[p, 2]
        an = (ey * hz - ez * hy) * nx + (ez * hx - ex * hz) * ny + (ex * hy - ey * hx) * nz
        san += an
        cx += an * (P[p, 0] + P[n, 0] + gx)
        cy += an * (P[p, 1] + P[n, 1] + gy)
        cz += an * (P[p, 2] + P[n, 2] + gz)
    centre = (gx, gy, gz)
    if san > vsmall(z):
        w = third / san
        centre = (w * cx, w * cy, w * cz)
    return centre, (half * sx, half * sy, half * sz)


@njit(**PJIT)
def face_geometry(P, F, out):
    """Face centres and area vectors into ``out`` (:class:`FaceGeometry`), OpenFOAM's
    ``face::areaAndCentre``: a triangle directly; a polygon fanned from its node average,
    the area the sum of the fan's, the centre the fan triangles' centres weighted by their
    areas projected on the face's unit normal (the node average if that sum is below
    ``vSmall``). ``P (n, 3)`` points, ``F`` :class:`Faces`.

    Every kernel here reads each field of a record into a local on a line of its own
    and computes a row in a helper: inside ``prange``, numba 0.68 drops the writes
    ``out.x[i] = v`` through a NamedTuple argument (numba issues #5872, #7135, #10338,
    open) and, measured here, through ``A, B, C, D = out.a, out.b, out.c, out.d``; the
    arrays stay as they were. ``A = out.a`` on its own line works."""
    OFF = F.offsets
    NOD = F.nodes
    C = out.centre
    A = out.area
    for f in prange(len(OFF) - 1):
        centre, area = _face_geometry(P, OFF, NOD, f)
        C[f, 0], C[f, 1], C[f, 2] = centre
        A[f, 0], A[f, 1], A[f, 2] = area


@njit(**JIT)
def _cell_geometry(PTR, REF, FC, FA, z, c):
    """``(centre, volume)`` of cell ``c`` (:func:`cell_geometry`)."""
    k0, k1 = PTR[c], PTR[c + 1]
    nan = like(z, np.nan)
    if k1 == k0:
        return (nan, nan, nan), nan
    ex, ey, ez = z, z, z
    for k in range(k0, k1):
        f, _ = _face_of(REF[k])
        ex += FC[f, 0]
        ey += FC[f, 1]
        ez += FC[f, 2]
    inv = like(z, 1.0) / (k1 - k0)
    ex, ey, ez = ex * inv, ey * inv, ez * inv
    v3, cx, cy, cz = z, z, z, z
    q1, q3 = like(z, 0.25), like(z, 0.75)
    for k in range(k0, k1):
        f, owned = _face_of(REF[k])
        pyr = FA[f, 0] * (FC[f, 0] - ex) + FA[f, 1] * (FC[f, 1] - ey)
        pyr += FA[f, 2] * (FC[f, 2] - ez)
        if not owned:
            pyr = -pyr
        v3 += pyr
        cx += pyr * (q3 * FC[f, 0] + q1 * ex)
        cy += pyr * (q3 * FC[f, 1] + q1 * ey)
        cz += pyr * (q3 * FC[f, 2] + q1 * ez)
    centre = (ex, ey, ez)
    if abs(v3) > vsmall(z):
        centre = (cx / v3, cy / v3, cz / v3)
    return centre, v3 * like(z, 1.0 / 3.0)


@njit(**PJIT)
def cell_geometry(CF, G, out):
    """Cell centres and volumes into ``out`` (:class:`CellGeometry`), OpenFOAM's
    ``primitiveMesh::makeCellCentresAndVols``: the estimate ``c_e`` is the mean of the
    cell's face centres; each face makes a pyramid with apex ``c_e`` of 3 × volume
    ``S·(x_f - c_e)`` (outward ``S``) and centre ``3/4 x_f + 1/4 c_e``; the centre is the
    volume-weighted mean of those (``c_e`` if the volume is below ``vSmall``). A cell
    without faces gets NaN. ``CF`` :class:`CellFaces`, ``G`` :class:`FaceGeometry`."""
    PTR = CF.ptr
    REF = CF.refs
    FC = G.centre
    FA = G.area
    X = out.centre
    V = out.volume
    z = zero(V)
    for c in prange(len(PTR) - 1):
        centre, volume = _cell_geometry(PTR, REF, FC, FA, z, c)
        X[c, 0], X[c, 1], X[c, 2] = centre
        V[c] = volume


@njit(**JIT)
def _face_values(P, OFF, NOD, OWN, NEI, FC, FA, CC, z, f):
    """The :class:`FaceValues` of face ``f``, a 6-tuple (:func:`face_values`)."""
    tiny = root_vsmall(z)
    nan = like(z, np.nan)
    o, nb = OWN[f], NEI[f]
    sx, sy, sz = FA[f, 0], FA[f, 1], FA[f, 2]
    smag = math.sqrt(sx * sx + sy * sy + sz * sz)
    ax, ay, az = FC[f, 0] - CC[o, 0], FC[f, 1] - CC[o, 1], FC[f, 2] - CC[o, 2]
    sa = sx * ax + sy * ay + sz * az
    cos_owner = sa / (math.sqrt(ax * ax + ay * ay + az * az) * smag + tiny)
    pyr_owner = sa * like(z, 1.0 / 3.0)
    cos_d, cos_nb, pyr_nb = nan, nan, nan
    if nb >= 0:
        dx, dy, dz = CC[nb, 0] - CC[o, 0], CC[nb, 1] - CC[o, 1], CC[nb, 2] - CC[o, 2]
        dmag = math.sqrt(dx * dx + dy * dy + dz * dz)
        sd = sx * dx + sy * dy + sz * dz
        cos_d = sd / (dmag * smag + tiny)
        bx, by, bz = CC[nb, 0] - FC[f, 0], CC[nb, 1] - FC[f, 1], CC[nb, 2] - FC[f, 2]
        sb = sx * bx + sy * by + sz * bz
        cos_nb = sb / (math.sqrt(bx * bx + by * by + bz * bz) * smag + tiny)
        pyr_nb = sb * like(z, 1.0 / 3.0)
        fd = like(z, 0.2) * dmag + tiny
    else:
        w = like(z, 1.0) / (smag + tiny)
        nx, ny, nz = sx * w, sy * w, sz * w
        na = nx * ax + ny * ay + nz * az
        dx, dy, dz = nx * na, ny * na, nz * na
        sd = sx * dx + sy * dy + sz * dz
        fd = like(z, 0.4) * math.sqrt(dx * dx + dy * dy + dz * dz) + tiny
    t = sa / (sd + tiny)
    vx, vy, vz = ax - t * dx, ay - t * dy, az - t * dz
    vmag = math.sqrt(vx * vx + vy * vy + vz * vz)
    w = like(z, 1.0) / (vmag + tiny)
    hx, hy, hz = vx * w, vy * w, vz * w
    for r in range(OFF[f], OFF[f + 1]):
        q = NOD[r]
        rx, ry, rz = P[q, 0] - FC[f, 0], P[q, 1] - FC[f, 1], P[q, 2] - FC[f, 2]
        fd = max(fd, abs(hx * rx + hy * ry + hz * rz))
    return cos_d, cos_owner, cos_nb, vmag / fd, pyr_owner, pyr_nb


@njit(**PJIT)
def face_values(P, F, G, CG, out):
    """The per-face values of :class:`FaceValues` into ``out``. ``P`` points, ``F``
    :class:`Faces`, ``G`` :class:`FaceGeometry`, ``CG`` :class:`CellGeometry`.

    Cosines are ``a·b / (|a| |b| + rootVSmall)`` (OpenFOAM's ``faceOrthogonality``).
    Skewness (``meshCheck::faceSkewness``): with ``a = x_f - C_P`` and ``d = C_N - C_P``,
    ``s = a - (S·a / (S·d + rootVSmall)) d``, normalised by the largest of ``0.2 |d|`` and
    the face's node distances from ``x_f`` along ``s``; a boundary face
    (``boundaryFaceSkewness``) takes ``d = n (n·a)``, ``n = S/(|S| + rootVSmall)``, and
    ``0.4 |d|``."""
    OFF = F.offsets
    NOD = F.nodes
    OWN = F.owner
    NEI = F.neighbour
    FC = G.centre
    FA = G.area
    CC = CG.centre
    COSD = out.cos_d
    COSO = out.cos_owner
    COSN = out.cos_neighbour
    SKEW = out.skewness
    PYRO = out.pyramid_owner
    PYRN = out.pyramid_neighbour
    z = zero(FC)
    for f in prange(len(OWN)):
        v = _face_values(P, OFF, NOD, OWN, NEI, FC, FA, CC, z, f)
        COSD[f], COSO[f], COSN[f], SKEW[f], PYRO[f], PYRN[f] = v


@njit(**IJIT)
def _det3(xx, xy, xz, yy, yz, zz):
    """Determinant of a symmetric 3 × 3 tensor."""
    return xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz)


@njit(**JIT)
def _cell_values(PTR, REF, NEI, FA, VOL, FV, z, c):
    """The :class:`CellValues` of cell ``c``, a 10-tuple (:func:`cell_values`)."""
    nan = like(z, np.nan)
    tiny = root_vsmall(z)
    k0, k1 = PTR[c], PTR[c + 1]
    if k1 == k0:
        return nan, nan, nan, nan, nan, nan, nan, nan, nan, nan
    COSD = FV.cos_d
    COSO = FV.cos_owner
    COSN = FV.cos_neighbour
    SKEW = FV.skewness
    PYRO = FV.pyramid_owner
    PYRN = FV.pyramid_neighbour
    inf = like(z, np.inf)
    cos_min, cos_in, oq, pyr = inf, inf, inf, inf
    sk_in, sk_bd = -inf, -inf
    # checkMesh's determinant: internal faces, scaled by their mean |S|.
    n_in, area_in = 0, z
    ixx, ixy, ixz, iyy, iyz, izz = z, z, z, z, z, z
    # snappyHexMesh's: all faces, S S^T / |S|, over the sum of |S|.
    area_all = z
    axx, axy, axz, ayy, ayz, azz = z, z, z, z, z, z
    mx, my, mz = z, z, z  # sum of |S| by component (cellClosedness)
    for k in range(k0, k1):
        f, owned = _face_of(REF[k])
        sx, sy, sz = FA[f, 0], FA[f, 1], FA[f, 2]
        smag = math.sqrt(sx * sx + sy * sy + sz * sz)
        if NEI[f] >= 0:
            cd = COSD[f]
            cos_in = min(cos_in, cd)
            sk_in = max(sk_in, SKEW[f])
            oq = min(oq, min(COSO[f] if owned else COSN[f], cd))
            pyr = min(pyr, PYRO[f] if owned else PYRN[f])
            n_in += 1
            area_in += smag
            ixx += sx * sx
            ixy += sx * sy
            ixz += sx * sz
            iyy += sy * sy
            iyz += sy * sz
            izz += sz * sz
        else:
            cos_min = min(cos_min, COSO[f])
            sk_bd = max(sk_bd, SKEW[f])
            oq = min(oq, COSO[f])
            pyr = min(pyr, PYRO[f])
        area_all += smag
        w = like(z, 1.0) / (smag + vsmall(z))
        axx += sx * sx * w
        axy += sx * sy * w
        axz += sx * sz * w
        ayy += sy * sy * w
        ayz += sy * sz * w
        azz += sz * sz * w
        mx += abs(sx)
        my += abs(sy)
        mz += abs(sz)
    one, degrees = like(z, 1.0), like(z, 180.0 / math.pi)
    cos_min = min(cos_min, cos_in)
    non_ortho = degrees * math.acos(max(-one, min(one, cos_min)))
    non_ortho_in = degrees * math.acos(max(-one, min(one, cos_in))) if n_in > 0 else nan
    det = z
    if n_in > 0:
        avg = area_in / n_in
        s = like(z, 1.0) / (avg * avg)
        det = abs(_det3(ixx * s, ixy * s, ixz * s, iyy * s, iyz * s, izz * s))
    s = like(z, 1.0) / (area_all + vsmall(z))
    snappy = like(z, 27.0) * _det3(axx * s, axy * s, axz * s, ayy * s, ayz * s, azz * s)
    lo, hi = min(mx, min(my, mz)), max(mx, max(my, mz))
    v = max(tiny, VOL[c])
    hydraulic = like(z, 1.0 / 6.0) * (mx + my + mz) / v ** like(z, 2.0 / 3.0)
    aspect = max(hi / (lo + tiny), hydraulic)
    return (
        non_ortho,
        non_ortho_in,
        max(sk_in, sk_bd),
        sk_in if n_in > 0 else nan,
        sk_bd if n_in < k1 - k0 else nan,
        pyr,
        det,
        snappy,
        aspect,
        oq,
    )


@njit(**PJIT)
def cell_values(F, CF, G, CG, FV, out):
    """The per-cell values of :class:`CellValues` into ``out``, gathered over each cell's
    faces (``F`` :class:`Faces`, ``CF`` :class:`CellFaces`; ``G``, ``CG``, ``FV``: the face
    geometry, the cell geometry and the :class:`FaceValues`). docs/spec.md §9.3 defines
    each value."""
    PTR = CF.ptr
    REF = CF.refs
    NEI = F.neighbour
    FA = G.area
    VOL = CG.volume
    NORTH = out.non_orthogonality
    NORTHI = out.internal_non_orthogonality
    SK = out.skewness
    SKI = out.internal_skewness
    SKB = out.boundary_skewness
    PYR = out.face_pyramid
    DET = out.determinant
    SDET = out.snappy_determinant
    AR = out.aspect_ratio
    OQ = out.orthogonal_quality
    z = zero(VOL)
    for c in prange(len(PTR) - 1):
        v = _cell_values(PTR, REF, NEI, FA, VOL, FV, z, c)
        NORTH[c], NORTHI[c], SK[c], SKI[c], SKB[c], PYR[c], DET[c], SDET[c], AR[c], OQ[c] = v


__all__ = [
    "CellFaces",
    "CellGeometry",
    "CellValues",
    "FaceGeometry",
    "FaceValues",
    "Faces",
    "cell_geometry",
    "cell_values",
    "face_geometry",
    "face_values",
    "root_vsmall",
    "vsmall",
    "zero",
]

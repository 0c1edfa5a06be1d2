"""Plain-NumPy reference of Verdict's element metrics (docs/spec.md §9.2), the kernels' oracle.

Each function follows the Verdict function of the same name in VTK 9.7's
``ThirdParty/verdict/vtkverdict`` (``V_TetMetric.cpp``, ``V_PyramidMetric.cpp``,
``V_WedgeMetric.cpp``, ``V_HexMetric.cpp``, and the triangle and quad helpers of
``V_TriMetric.cpp`` and ``V_QuadMetric.cpp`` they call), operation by operation: the same
differences, the same order of sums and products, the same element scaling
(``elem_scaling``: positions or edges divided by the bounding-box diagonal), the same
thresholds (``VERDICT_DBL_MIN``) and the same clipping to ``±VERDICT_DBL_MAX``. So the
arithmetic gives VTK's bits; only ``acos`` and ``pow`` (here ``np.arccos``, ``np.cbrt``) may
differ by an ulp. Everything is vectorized over cells, float64, ``X (N, k, 3)`` in VTK node
order. Written for clarity, not speed (``hepsmooth.kernels.metrics.verdict`` is fast).
"""

from __future__ import annotations

import numpy as np

DBL_MIN = 2.2204460492503131e-015  # VERDICT_DBL_MIN
DBL_MAX = 1.0e30  # VERDICT_DBL_MAX
PI = 3.1415926535897932384626
SQRT2 = 1.414213562373095048801689
SQRT3 = 1.732050807568877293527446
SQRT6 = 2.449489742783178098197284
NORMAL_COEFF = 180.0 * 0.3183098861837906715377675267450287  # V_TetMetric.cpp

# --- VerdictVector arithmetic on (N, 3) arrays, component by component ------------------


def dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def cross(a, b):
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def length(a):
    return np.sqrt(dot(a, a))


def normalize(a):
    """``VerdictVector::normalize``: ``a / |a|``, the zero vector when ``|a| <= 2 DBL_MIN``."""
    mag = length(a)
    ok = mag > DBL_MIN * 2.0
    return np.where(ok[:, None], a / np.where(ok, mag, 1.0)[:, None], 0.0), np.where(ok, mag, 0.0)


def vsum(*vs):
    out = vs[0]
    for v in vs[1:]:
        out = out + v
    return out


def elem_scaling(X):
    """``elem_scaling``: ``(centre (N, 3), scale (N,))``, the vertex centroid and the bounding
    box diagonal (``0, 1`` when the diagonal is below ``DBL_MIN``)."""
    k = X.shape[1]
    center = vsum(*[X[:, j] for j in range(k)]) / float(k)
    span = X.max(axis=1) - X.min(axis=1)
    scale = length(span)
    small = scale < DBL_MIN
    return np.where(small[:, None], 0.0, center), np.where(small, 1.0, scale)


def scaled_points(X):
    center, scale = elem_scaling(X)
    return (X - center[:, None]) / scale[:, None, None]


def clip(v):
    """Verdict's ``v > 0 ? fmin(v, DBL_MAX) : fmax(v, -DBL_MAX)`` (NaN gives ``-DBL_MAX``)."""
    with np.errstate(invalid="ignore"):
        return np.where(v > 0, np.fmin(v, DBL_MAX), np.fmax(v, -DBL_MAX))


def fix_range(v):
    """``V_TetMetric.cpp``'s ``fix_range``: NaN and ``>= DBL_MAX`` give ``DBL_MAX``."""
    return np.where(np.isnan(v), DBL_MAX, np.clip(v, -DBL_MAX, DBL_MAX))


def tmin(a, b):
    """C's ``a < b ? a : b`` (NaN-propagation as Verdict's folds have it)."""
    return np.where(a < b, a, b)


def tmax(a, b):
    """C's ``a > b ? a : b``."""
    return np.where(a > b, a, b)


def _err(f):
    def wrapped(X):
        with np.errstate(all="ignore"):
            return f(np.asarray(X, dtype=np.float64))

    wrapped.__name__ = f.__name__
    wrapped.__doc__ = f.__doc__
    return wrapped


# --- tetrahedra -------------------------------------------------------------------------


def _tet_sides_jacobian(p):
    side0 = p[:, 1] - p[:, 0]
    side2 = p[:, 0] - p[:, 2]
    side3 = p[:, 3] - p[:, 0]
    return dot(side3, cross(side2, side0))


@_err
def tet_jacobian(X):
    return _tet_sides_jacobian(X)


@_err
def tet_volume(X):
    side2 = X[:, 1] - X[:, 0]
    side0 = X[:, 2] - X[:, 0]
    side3 = X[:, 3] - X[:, 0]
    return dot(side3, cross(side2, side0)) / 6.0


@_err
def tet_scaled_jacobian(X):
    _, s = elem_scaling(X)
    s = s[:, None]
    side0 = (X[:, 1] - X[:, 0]) / s
    side1 = (X[:, 2] - X[:, 1]) / s
    side2 = (X[:, 0] - X[:, 2]) / s
    side3 = (X[:, 3] - X[:, 0]) / s
    side4 = (X[:, 3] - X[:, 1]) / s
    side5 = (X[:, 3] - X[:, 2]) / s
    jacobi = dot(side3, cross(side2, side0))
    l0, l1, l2, l3, l4, l5 = (dot(v, v) for v in (side0, side1, side2, side3, side4, side5))
    prods = [l0 * l2 * l3, l0 * l1 * l4, l1 * l2 * l5, l3 * l4 * l5]
    best = prods[0]
    for q in prods[1:]:
        best = np.where(q > best, q, best)
    lp = np.sqrt(best)
    lp = np.where(lp < np.abs(jacobi), np.abs(jacobi), lp)
    return np.where(lp < DBL_MIN, DBL_MAX, SQRT2 * jacobi / lp)


@_err
def tet_aspect_ratio(X):
    _, s = elem_scaling(X)
    s = s[:, None]
    ab = (X[:, 1] - X[:, 0]) / s
    ac = (X[:, 2] - X[:, 0]) / s
    ad = (X[:, 3] - X[:, 0]) / s
    det = dot(ab, cross(ac, ad))
    bc = (X[:, 2] - X[:, 1]) / s
    bd = (X[:, 3] - X[:, 1]) / s
    cd = (X[:, 3] - X[:, 2]) / s
    ab2, bc2, ac2, ad2, bd2, cd2 = (dot(v, v) for v in (ab, bc, ac, ad, bd, cd))
    A = tmax(ab2, bc2)
    B = tmax(ac2, ad2)
    C = tmax(bd2, cd2)
    D = tmax(A, B)
    hm = np.where(D > C, np.sqrt(D), np.sqrt(C))
    A = length(cross(ab, bc))
    B = length(cross(ab, ad))
    C = length(cross(ac, ad))
    D = length(cross(bc, cd))
    ratio = SQRT6 / 12.0 * hm * (A + B + C + D) / np.abs(det)
    return np.where(np.abs(det) < DBL_MIN, DBL_MAX, fix_range(ratio))


@_err
def tet_condition(X):
    _, s = elem_scaling(X)
    s = s[:, None]
    side0 = (X[:, 1] - X[:, 0]) / s
    side2 = (X[:, 0] - X[:, 2]) / s
    side3 = (X[:, 3] - X[:, 0]) / s
    c1 = side0
    c2 = (-2.0 * side2 - side0) / SQRT3
    c3 = (3.0 * side3 + side2 - side0) / SQRT6
    term1 = dot(c1, c1) + dot(c2, c2) + dot(c3, c3)
    x12, x23, x13 = cross(c1, c2), cross(c2, c3), cross(c1, c3)
    term2 = dot(x12, x12) + dot(x23, x23) + dot(x13, x13)
    det = dot(c1, cross(c2, c3))
    out = np.sqrt(term1) * np.sqrt(term2) / (3.0 * det)
    return np.where(np.abs(det) <= DBL_MIN, DBL_MAX, out)


@_err
def tet_edge_ratio(X):
    _, s = elem_scaling(X)
    s = s[:, None]
    pairs = ((0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3))
    a2, b2, c2, d2, e2, f2 = (dot(v, v) for v in ((X[:, j] - X[:, i]) / s for i, j in pairs))
    mab, Mab = np.where(a2 < b2, a2, b2), np.where(a2 < b2, b2, a2)
    mcd, Mcd = np.where(c2 < d2, c2, d2), np.where(c2 < d2, d2, c2)
    mef, Mef = np.where(e2 < f2, e2, f2), np.where(e2 < f2, f2, e2)
    m2 = tmin(tmin(mab, mcd), mef)
    M2 = tmax(tmax(Mab, Mcd), Mef)
    return np.where(m2 < DBL_MIN, DBL_MAX, fix_range(np.sqrt(M2 / m2)))


@_err
def tet_shape(X):
    _, s = elem_scaling(X)
    s = s[:, None]
    e0 = (X[:, 1] - X[:, 0]) / s
    e1 = (X[:, 0] - X[:, 2]) / s
    e2 = (X[:, 3] - X[:, 0]) / s
    jac = dot(e2, cross(e1, e0))
    c = np.cbrt(np.maximum(SQRT2 * jac, 0.0))
    num = 3 * (c * c)
    den = 1.5 * (dot(e0, e0) + dot(e1, e1) + dot(e2, e2)) - (
        dot(e0, -e1) + dot(-e1, e2) + dot(e2, e0)
    )
    shape = fix_range(np.maximum(num / den, 0.0))
    return np.where((jac < DBL_MIN) | (den < DBL_MIN), 0.0, shape)


@_err
def tet_equiangle_skew(X):
    def n(i, j):
        return normalize(X[:, j] - X[:, i])[0]

    ab, ac, ad, bc, bd, cd = n(0, 1), n(0, 2), n(0, 3), n(1, 2), n(1, 3), n(2, 3)
    abc = normalize(cross(bc, ab))[0]
    abd = normalize(cross(ab, ad))[0]
    acd = normalize(cross(cd, ad))[0]
    bcd = normalize(cross(bc, cd))[0]
    dihedral = [
        np.arccos(-dot(abc, abd)),
        np.arccos(-dot(abc, acd)),
        np.arccos(-dot(abc, bcd)),
        np.arccos(-dot(abd, acd)),
        np.arccos(-dot(abd, bcd)),
        np.arccos(-dot(acd, bcd)),
    ]
    lo = hi = dihedral[0]
    for a in dihedral[1:]:
        lo = tmin(lo, a)
        hi = tmax(hi, a)
    theta = np.arccos(1 / 3.0) * NORMAL_COEFF
    d_max = (hi * NORMAL_COEFF - theta) / (180 - theta)
    d_min = (theta - lo * NORMAL_COEFF) / theta
    face = [
        np.arccos(-dot(ab, bc)),
        np.arccos(dot(bc, ac)),
        np.arccos(dot(ac, ab)),
        np.arccos(-dot(ab, bd)),
        np.arccos(dot(bd, ad)),
        np.arccos(dot(ad, ab)),
        np.arccos(-dot(bc, cd)),
        np.arccos(dot(cd, bd)),
        np.arccos(dot(bd, bc)),
        np.arccos(dot(ad, cd)),
        np.arccos(-dot(cd, ac)),
        np.arccos(dot(ac, ad)),
    ]
    lo = np.full(len(X), 360.0)
    hi = np.zeros(len(X))
    for a in face:
        lo = np.where(a < lo, a, lo)
        hi = np.where(a > hi, a, hi)
    s_max = (hi * NORMAL_COEFF - 60.0) / 120.0
    s_min = (60.0 - lo * NORMAL_COEFF) / 60.0
    return tmax(tmax(tmax(d_min, d_max), s_min), s_max)


# --- triangle and quad faces (V_TriMetric.cpp, V_QuadMetric.cpp) -----------------------


def interior_angle(a, b):
    """``VerdictVector::interior_angle`` in degrees."""
    l1, l2 = length(a), length(b)
    ok = (l1 > 0) & (l2 > 0)
    c = np.where(ok, dot(a, b) / np.where(ok, l1 * l2, 1.0), 0.0)
    c = np.where((c > 1.0) & (c < 1.0001), 1.0, c)
    c = np.where((c < -1.0) & (c > -1.0001), -1.0, c)
    rad = np.where((c >= -1.0) & (c <= 1.0), np.arccos(np.clip(c, -1.0, 1.0)), 0.0)
    return (rad * 180.0) / PI


def _tri_angle(p0, p1, p2, largest):
    s0, s1, s2 = p1 - p0, p2 - p1, p2 - p0
    ls = [dot(s0, s0), dot(s1, s1), dot(s2, s2)]
    if largest:
        pick = np.where(ls[1] > ls[0], 1, 0)
        pick = np.where(ls[2] > np.choose(pick, ls), 2, pick)
    else:
        pick = np.where(ls[1] < ls[0], 1, 0)
        pick = np.where(ls[2] < np.choose(pick, ls), 2, pick)
    angle = np.choose(
        pick, [interior_angle(s2, s1), interior_angle(s0, s2), interior_angle(s0, -s1)]
    )
    zero = (ls[0] == 0.0) | (ls[1] == 0.0) | (ls[2] == 0.0)
    return np.where(zero, 0.0, clip(angle))


def tri_equiangle_skew(p0, p1, p2):
    lo = _tri_angle(p0, p1, p2, False)
    hi = _tri_angle(p0, p1, p2, True)
    s_max = (hi - 60.0) / 120.0
    s_min = (60.0 - lo) / 60.0
    return np.where(s_max > s_min, s_max, s_min)


def signed_corner_areas(q0, q1, q2, q3):
    e = [q1 - q0, q2 - q1, q3 - q2, q0 - q3]
    normals = [cross(e[3], e[0]), cross(e[0], e[1]), cross(e[1], e[2]), cross(e[2], e[3])]
    unit = normalize(cross(e[0] - e[2], e[1] - e[3]))[0]
    return [dot(unit, nrm) for nrm in normals]


def quad_min_max_angle(q0, q1, q2, q3):
    """``quad_minimum_maximum_angle``: ``(min, max)`` corner angles in degrees."""
    e = [q1 - q0, q2 - q1, q3 - q2, q0 - q3]
    L = [length(v) for v in e]
    lo = np.full(len(q0), 360.0)
    hi = np.zeros(len(q0))
    for i in range(4):
        j = (i + 1) % 4
        a = np.arccos(-dot(e[i], e[j]) / (L[i] * L[j]))
        lo, hi = np.fmin(a, lo), np.fmax(a, hi)
    hi = hi * 180.0 / PI
    lo = lo * 180.0 / PI
    lo = np.fmax(lo, -DBL_MAX)
    areas = signed_corner_areas(q0, q1, q2, q3)
    neg = (areas[0] < 0) | (areas[1] < 0) | (areas[2] < 0) | (areas[3] < 0)
    hi = np.fmax(np.where(neg, 360 - hi, hi), -DBL_MAX)
    short = (L[0] <= DBL_MIN) | (L[1] <= DBL_MIN) | (L[2] <= DBL_MIN) | (L[3] <= DBL_MIN)
    lo, hi = np.where(short, 360.0, lo), np.where(short, 0.0, hi)
    collapsed = np.all(q3 == q2, axis=-1)
    lo = np.where(collapsed, _tri_angle(q0, q1, q2, False), lo)
    hi = np.where(collapsed, _tri_angle(q0, q1, q2, True), hi)
    return lo, hi


def quad_equiangle_skew(q0, q1, q2, q3):
    lo, hi = quad_min_max_angle(q0, q1, q2, q3)
    s_max = (hi - 90.0) / 90.0
    s_min = (90.0 - lo) / 90.0
    return np.where(s_max > s_min, s_max, s_min)


def quad_shape(q0, q1, q2, q3):
    areas = signed_corner_areas(q0, q1, q2, q3)
    e = [q1 - q0, q2 - q1, q3 - q2, q0 - q3]
    _, s = elem_scaling(np.stack([q0, q1, q2, q3], axis=1))
    e = [v / s[:, None] for v in e]
    areas = [a / (s * s) for a in areas]
    ls = [dot(v, v) for v in e]
    shape = np.full(len(q0), DBL_MAX)
    for i in range(4):
        shape = np.fmin(areas[i] / (ls[i] + ls[(i + 3) % 4]), shape)
    shape = shape * 2
    shape = clip(np.where(shape < DBL_MIN, 0.0, shape))
    short = (ls[0] <= DBL_MIN) | (ls[1] <= DBL_MIN) | (ls[2] <= DBL_MIN) | (ls[3] <= DBL_MIN)
    return np.where(short, 0.0, shape)


def _faces_skew(X, tris, quads, quads_first):
    skews = [tri_equiangle_skew(*(X[:, i] for i in t)) for t in tris]
    qs = [quad_equiangle_skew(*(X[:, i] for i in q)) for q in quads]
    order = qs + skews if quads_first else skews + qs
    out = order[0]
    for s in order[1:]:
        out = tmax(out, s)
    return out


# --- pyramids ---------------------------------------------------------------------------

PYRAMID_TETS = ((0, 1, 2, 4), (0, 2, 3, 4), (0, 1, 3, 4), (1, 2, 3, 4))


@_err
def pyramid_volume(X):
    c = vsum(X[:, 0], X[:, 1], X[:, 2], X[:, 3]) / 4
    vol = 0.0
    for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
        vol = vol + tet_volume(np.stack([X[:, a], X[:, b], c, X[:, 4]], axis=1))
    return vol


@_err
def pyramid_jacobian(X):
    j = [tet_jacobian(X[:, list(t)]) for t in PYRAMID_TETS]
    return tmin(tmin(j[0], j[1]), tmin(j[2], j[3]))


@_err
def pyramid_scaled_jacobian(X):
    s = [tet_scaled_jacobian(X[:, list(t)]) for t in PYRAMID_TETS]
    m = np.fmin(s[0], np.fmin(s[1], np.fmin(s[2], s[3])))
    m2 = m * 2.0 / SQRT2
    return np.where(m <= 0.0, 0.0, np.where(m2 < 1.0, m2, 1.0 - (m2 - 1.0)))


@_err
def pyramid_shape(X):
    s1 = quad_shape(X[:, 0], X[:, 1], X[:, 2], X[:, 3])
    centroid = vsum(X[:, 0], X[:, 1], X[:, 2], X[:, 3]) / 4.0
    normal = cross(X[:, 1] - X[:, 0], X[:, 3] - X[:, 0])
    pq = X[:, 4] - centroid
    dist = dot(pq, normal) / length(normal)
    cos = dist / length(pq)
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 4), (2, 4), (3, 4)]
    ls = [dot(X[:, j] - X[:, i], X[:, j] - X[:, i]) for i, j in edges]
    big = np.fmin(ls[0], ls[1])
    for v in ls[2:]:
        big = np.fmax(big, v)
    longest = np.sqrt(big) * (SQRT2 / 2.0)
    d = np.where(dist < longest, dist / longest, longest / dist)
    shape = s1 * cos * d
    return np.where((s1 == 0.0) | (dist <= 0) | (cos <= 0.0), 0.0, shape)


@_err
def pyramid_equiangle_skew(X):
    tris = ((0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4))
    return _faces_skew(X, tris, ((0, 1, 2, 3),), quads_first=True)


# --- wedges -----------------------------------------------------------------------------

#: Corner ``(c, vec1 head, vec2 head, vec3 head)`` of wedge_jacobian/scaled_jacobian/shape:
#: ``J = vec2 . (vec1 x vec3)``.
WEDGE_CORNERS = (
    (0, 1, 3, 2),
    (1, 2, 4, 0),
    (2, 0, 5, 1),
    (3, 0, 4, 5),
    (4, 1, 5, 3),
    (5, 3, 4, 2),
)
WEDGE_VOLUME_TETS = (
    (0, 3, "c0", "c2"),
    (1, 4, "c1", "c0"),
    (2, 5, "c2", "c1"),
    ("c0", "c2", "c1", 0),
    (1, "c0", "c1", 0),
    (2, 1, "c1", 0),
    (2, "c1", "c2", 0),
    ("c0", "c1", "c2", 3),
    (5, "c2", "c1", 3),
    (4, 5, "c1", 3),
    (4, "c1", "c0", 3),
)
WEDGE_FROBENIUS_TETS = (
    (0, 1, 2, 3),
    (1, 2, 0, 4),
    (2, 0, 1, 5),
    (3, 5, 4, 0),
    (4, 3, 5, 1),
    (5, 4, 3, 2),
)


def _wedge_corner(X, corner, s=None):
    c, a, b, d = corner
    v1, v2, v3 = X[:, a] - X[:, c], X[:, b] - X[:, c], X[:, d] - X[:, c]
    if s is not None:
        v1, v2, v3 = v1 / s[:, None], v2 / s[:, None], v3 / s[:, None]
    return v1, v2, v3, dot(v2, cross(v1, v3))


@_err
def wedge_jacobian(X):
    m = None
    for corner in WEDGE_CORNERS:
        j = _wedge_corner(X, corner)[3]
        m = j if m is None else np.fmin(j, m)
    return clip(m)


@_err
def wedge_scaled_jacobian(X):
    m = None
    for corner in WEDGE_CORNERS:
        v1, v2, v3, j = _wedge_corner(X, corner)
        q = j / np.sqrt(dot(v1, v1) * dot(v2, v2) * dot(v3, v3))
        m = q if m is None else np.fmin(q, m)
    return clip(m * (2 / SQRT3))


@_err
def wedge_shape(X):
    _, s = elem_scaling(X)
    m = np.ones(len(X))
    bad = np.zeros(len(X), dtype=bool)
    for corner in WEDGE_CORNERS:
        v1, v2, v3, j = _wedge_corner(X, corner, s)
        bad |= ~(j > DBL_MIN)
        c = np.cbrt(np.maximum(j * 2.0 / SQRT3, 0.0))
        m = np.fmin(3.0 * (c * c) / (dot(v1, v1) + dot(v2, v2) + dot(v3, v3)), m)
    return np.where(bad | (m < DBL_MIN), 0.0, m)


def tet_aspect_frobenius(X):
    _, s = elem_scaling(X)
    u = (X[:, 1] - X[:, 0]) / s[:, None]
    v = (X[:, 2] - X[:, 0]) / s[:, None]
    w = (X[:, 3] - X[:, 0]) / s[:, None]
    den = dot(u, cross(v, w))
    den = den * den
    den = den * 2.0
    den = 3.0 * np.cbrt(den)
    num = dot(u, u)
    num = num + dot(v, v)
    num = num + dot(w, w)
    num = num * 1.5
    num = num - dot(v, u)
    num = num - dot(w, u)
    num = num - dot(w, v)
    return np.where(den < DBL_MIN, DBL_MAX, fix_range(num / den))


@_err
def wedge_condition(X):
    a = [tet_aspect_frobenius(X[:, list(t)]) for t in WEDGE_FROBENIUS_TETS]
    m = np.fmax(a[0], np.fmax(a[1], np.fmax(a[2], np.fmax(a[3], np.fmax(a[4], a[5])))))
    return np.where(m >= DBL_MAX, DBL_MAX, np.fmax(m / 1.16477, 1.0))


@_err
def wedge_edge_ratio(X):
    edges = ((0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (0, 3), (1, 4), (2, 5))
    ls = [dot(X[:, j] - X[:, i], X[:, j] - X[:, i]) for i, j in edges]
    hi = lo = ls[0]
    for v in ls[1:]:
        hi = np.where(hi <= v, v, hi)
        lo = np.where(v <= lo, v, lo)
    r = np.sqrt(hi / lo)
    return np.where(np.isnan(r), DBL_MAX, np.where(r < 1.0, 1.0, np.fmin(r, DBL_MAX)))


@_err
def wedge_volume(X):
    c = {
        "c0": vsum(X[:, 0], X[:, 1], X[:, 3], X[:, 4]) / 4,
        "c1": vsum(X[:, 1], X[:, 2], X[:, 4], X[:, 5]) / 4,
        "c2": vsum(X[:, 2], X[:, 0], X[:, 3], X[:, 5]) / 4,
    }
    vol = 0.0
    for t in WEDGE_VOLUME_TETS:
        pts = np.stack([c[i] if isinstance(i, str) else X[:, i] for i in t], axis=1)
        vol = vol + tet_volume(pts)
    return vol


@_err
def wedge_equiangle_skew(X):
    tris = ((0, 1, 2), (3, 4, 5))
    quads = ((0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5))
    return _faces_skew(X, tris, quads, quads_first=False)


# --- hexahedra --------------------------------------------------------------------------

#: Corner ``(c, xxi head, xet head, xze head)``: ``J = xxi . (xet x xze)``.
HEX_CORNERS = (
    (0, 1, 3, 4),
    (1, 2, 0, 5),
    (2, 3, 1, 6),
    (3, 0, 2, 7),
    (4, 7, 5, 0),
    (5, 4, 6, 1),
    (6, 5, 7, 2),
    (7, 6, 4, 3),
)
HEX_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4))
HEX_EDGES += ((0, 4), (1, 5), (2, 6), (3, 7))
HEX_FACES = ((0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7), (3, 2, 1, 0), (4, 5, 6, 7))
#: ``calc_hex_efg``'s principal axes 1, 2, 3: sums of ``p[a] - p[b]`` over the pairs.
HEX_EFG = (
    ((1, 0), (2, 3), (5, 4), (6, 7)),
    ((2, 0), (3, 1), (6, 4), (7, 5)),
    ((4, 0), (5, 1), (6, 2), (7, 3)),
)


def _efg(P, which):
    return vsum(*[P[:, a] - P[:, b] for a, b in HEX_EFG[which]])


def _hex_frames(P, center=True):
    """``(xxi, xet, xze)`` of the centre (``calc_hex_efg`` 1, 2, 3) and of the 8 corners."""
    out = [(_efg(P, 0), _efg(P, 1), _efg(P, 2))] if center else []
    for c, a, b, d in HEX_CORNERS:
        out.append((P[:, a] - P[:, c], P[:, b] - P[:, c], P[:, d] - P[:, c]))
    return out


@_err
def hex_jacobian(X):
    m = np.full(len(X), DBL_MAX)
    for i, (xxi, xet, xze) in enumerate(_hex_frames(X)):
        j = dot(xxi, cross(xet, xze))
        j = j / 64.0 if i == 0 else j
        m = np.where(j < m, j, m)
    return clip(m)


@_err
def hex_scaled_jacobian(X):
    P = scaled_points(X)
    m = np.full(len(X), DBL_MAX)
    short = np.zeros(len(X), dtype=bool)
    for xxi, xet, xze in _hex_frames(P):
        j = dot(xxi, cross(xet, xze))
        l1, l2, l3 = dot(xxi, xxi), dot(xet, xet), dot(xze, xze)
        short |= (l1 <= DBL_MIN) | (l2 <= DBL_MIN) | (l3 <= DBL_MIN)
        q = j / np.sqrt(l1 * l2 * l3)
        m = np.where(q < m, q, m)
    return np.where(short, DBL_MAX, clip(m))


@_err
def hex_shape(X):
    P = scaled_points(X)
    m = np.ones(len(X))
    bad = np.zeros(len(X), dtype=bool)
    for xxi, xet, xze in _hex_frames(P, center=False):
        det = dot(xxi, cross(xet, xze))
        bad |= ~(det > DBL_MIN)
        c = np.cbrt(np.maximum(det, 0.0))
        shape = 3 * (c * c) / (dot(xxi, xxi) + dot(xet, xet) + dot(xze, xze))
        m = np.where(shape < m, shape, m)
    m = np.where(m <= DBL_MIN, 0.0, m)
    return np.where(bad, 0.0, clip(m))


@_err
def hex_condition(X):
    P = scaled_points(X)
    cond = None
    for xxi, xet, xze in _hex_frames(P, center=False):
        det = dot(xxi, cross(xet, xze))
        term1 = dot(xxi, xxi) + dot(xet, xet) + dot(xze, xze)
        a, b, c = cross(xxi, xet), cross(xet, xze), cross(xze, xxi)
        term2 = dot(a, a) + dot(b, b) + dot(c, c)
        q = np.where(det <= DBL_MIN, DBL_MAX, np.sqrt(term1 * term2) / det)
        cond = q if cond is None else np.where(q > cond, q, cond)
    return np.where(cond >= DBL_MAX, DBL_MAX, np.where(cond <= -DBL_MAX, -DBL_MAX, cond / 3.0))


@_err
def hex_skew(X):
    P = scaled_points(X)
    e = [normalize(_efg(P, i)) for i in range(3)]
    short = (e[0][1] <= DBL_MIN) | (e[1][1] <= DBL_MIN) | (e[2][1] <= DBL_MIN)
    s1 = np.abs(dot(e[0][0], e[1][0]))
    s2 = np.abs(dot(e[0][0], e[2][0]))
    s3 = np.abs(dot(e[1][0], e[2][0]))
    return np.where(short, DBL_MAX, clip(np.fmax(s1, np.fmax(s2, s3))))


@_err
def hex_edge_ratio(X):
    _, s = elem_scaling(X)
    ls = [dot(v, v) for v in ((X[:, j] - X[:, i]) / s[:, None] for i, j in HEX_EDGES)]
    lo, hi = [], []
    for i in range(0, 12, 2):
        a, b = ls[i], ls[i + 1]
        lo.append(np.where(a < b, a, b))
        hi.append(np.where(a < b, b, a))
    m2 = lo[0]
    for v in lo[1:]:
        m2 = tmin(m2, v)
    # Verdict takes the longest of the first six edges only (its M2 is recomputed so).
    M2 = tmax(tmax(hi[0], hi[1]), hi[2])
    return np.where(m2 < DBL_MIN, DBL_MAX, clip(np.sqrt(M2 / m2)))


@_err
def hex_volume(X):
    fc = [vsum(*[X[:, i] for i in f]) * 0.25 for f in HEX_FACES]
    hc = vsum(*[X[:, i] for i in range(8)]) * 0.125
    vol = 0.0
    for i, f in enumerate(HEX_FACES):
        s4 = hc - fc[i]
        side = [hc - X[:, f[s]] for s in range(4)]
        for j in range(3):
            vol = vol + dot(s4, cross(side[j + 1], side[j])) / 6.0
        vol = vol + dot(s4, cross(side[0], side[3])) / 6.0
    return clip(vol)


@_err
def hex_equiangle_skew(X):
    lo = np.full(len(X), 360.0)
    hi = np.zeros(len(X))
    for f in ((0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7), (4, 5, 6, 7), (3, 2, 1, 0)):
        a, b = quad_min_max_angle(*(X[:, i] for i in f))
        lo = np.where(a < lo, a, lo)
        hi = np.where(b > hi, b, hi)
    s_max = (hi - 90.0) / 90.0
    s_min = (90.0 - lo) / 90.0
    return np.where(s_max > s_min, s_max, s_min)


#: ``REFERENCE[type][metric]``: the defined (type, metric) pairs (docs/spec.md §9.2).
REFERENCE = {
    "tetra": {
        "scaled-jacobian": tet_scaled_jacobian,
        "shape": tet_shape,
        "condition": tet_condition,
        "aspect-ratio": tet_aspect_ratio,
        "edge-ratio": tet_edge_ratio,
        "volume": tet_volume,
        "equiangle-skew": tet_equiangle_skew,
        "jacobian": tet_jacobian,
    },
    "pyramid": {
        "scaled-jacobian": pyramid_scaled_jacobian,
        "shape": pyramid_shape,
        "volume": pyramid_volume,
        "equiangle-skew": pyramid_equiangle_skew,
        "jacobian": pyramid_jacobian,
    },
    "wedge": {
        "scaled-jacobian": wedge_scaled_jacobian,
        "shape": wedge_shape,
        "condition": wedge_condition,
        "edge-ratio": wedge_edge_ratio,
        "volume": wedge_volume,
        "equiangle-skew": wedge_equiangle_skew,
        "jacobian": wedge_jacobian,
    },
    "hexahedron": {
        "scaled-jacobian": hex_scaled_jacobian,
        "shape": hex_shape,
        "condition": hex_condition,
        "skew": hex_skew,
        "edge-ratio": hex_edge_ratio,
        "volume": hex_volume,
        "equiangle-skew": hex_equiangle_skew,
        "jacobian": hex_jacobian,
    },
}


def reference_metric(cell_type: str, metric: str, X) -> np.ndarray:
    """Verdict's ``metric`` of the ``cell_type`` cells ``X (N, k, 3)``; NaN where Verdict has
    no such metric for the type."""
    X = np.asarray(X, dtype=np.float64)
    f = REFERENCE[cell_type].get(metric)
    return np.full(len(X), np.nan) if f is None else f(X)

"""Verdict's element metrics (docs/spec.md §9.2) of tets, pyramids, wedges and hexahedra.

Each lane function follows the Verdict function of the same name in VTK 9.7
(``ThirdParty/verdict/vtkverdict/V_*Metric.cpp``) operation by operation, as the NumPy
reference :mod:`hepsmooth.testing.reference_verdict` does: the same differences and
order of sums, the same element scaling, thresholds (``DBL_MIN``) and clipping to
``±DBL_MAX``, so that the arithmetic gives VTK's bits and only ``acos`` and the cube
root may differ by an ulp. ``pow(x, 2/3)`` is ``floatmath.cbrt(x)²`` (vectorizes, where
``pow`` is a libm call). The angle metrics take the ``acos`` of the extreme cosine only:
``acos`` is decreasing, so the smallest angle is the ``acos`` of the largest cosine, and
Verdict's folds over angles (with their NaN conventions) are folds over cosines here —
4 ``acos`` per tet instead of 18, 12 per hexahedron instead of 24.

The kernels (:data:`KERNELS`, one per cell type) take a point array ``P (num_points, 3)``
(float32 or float64: the arithmetic runs in that type), the cells' node ids ``cells
(N, k)`` (int64, VTK node order) and ``slots (len(METRICS),)`` int64: the row of ``out``
each metric goes to, -1 for the metrics not wanted. ``out (rows, N)`` (the points' dtype)
gets one row per wanted metric; a metric Verdict does not define for the type gets NaN.
Blocks of ``blocks.BLOCK`` cells are gathered coordinate-major once and every wanted
metric then runs over the block while it is in L1 (``kernels.blocks``); blocks run in
``prange``, each cell independently, so results do not depend on the thread count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .. import blocks
from ..floatmath import acos, cbrt, like
from ..geometry import IJIT, JIT, PJIT, add, cross, dot, sub

#: The metrics, in the order of ``slots``.
METRICS = (
    "scaled-jacobian",
    "shape",
    "condition",
    "aspect-ratio",
    "skew",
    "edge-ratio",
    "volume",
    "equiangle-skew",
    "jacobian",
)
SCALED_JACOBIAN, SHAPE, CONDITION, ASPECT_RATIO, SKEW = 0, 1, 2, 3, 4
EDGE_RATIO, VOLUME, EQUIANGLE_SKEW, JACOBIAN = 5, 6, 7, 8

#: The metrics Verdict (VTK's ``vtkMeshQuality``) defines for each type.
DEFINED = {
    "tetra": frozenset(METRICS) - {"skew"},
    "pyramid": frozenset({"scaled-jacobian", "shape", "volume", "equiangle-skew", "jacobian"}),
    "wedge": frozenset(METRICS) - {"skew", "aspect-ratio"},
    "hexahedron": frozenset(METRICS) - {"aspect-ratio"},
}

DBL_MIN = 2.2204460492503131e-015  # VERDICT_DBL_MIN
DBL_MAX = 1.0e30  # VERDICT_DBL_MAX
PI = 3.1415926535897932384626
SQRT2 = 1.414213562373095048801689
SQRT3 = 1.732050807568877293527446
SQRT6 = 2.449489742783178098197284
NORMAL_COEFF = 180.0 * 0.3183098861837906715377675267450287
THETA = math.acos(1 / 3.0) * NORMAL_COEFF  # the regular tet's dihedral angle, degrees

# --- VerdictVector helpers -------------------------------------------------------------


@njit(**IJIT)
def div(p, s):
    """``p / s`` component by component (Verdict divides; a reciprocal would round apart)."""
    return (p[0] / s, p[1] / s, p[2] / s)


@njit(**IJIT)
def neg(p):
    return (-p[0], -p[1], -p[2])


@njit(**IJIT)
def length(p):
    return math.sqrt(dot(p, p))


@njit(**IJIT)
def normalize(p):
    """``VerdictVector::normalize``: ``(p / |p|, |p|)``, ``(0, 0)`` when ``|p| <= 2 DBL_MIN``."""
    mag = length(p)
    zero = like(mag, 0.0)
    if mag > like(mag, DBL_MIN * 2.0):
        return div(p, mag), mag
    return (zero, zero, zero), zero


# Loops over the nodes of a cell are written out: a tuple indexed by a loop variable is
# copied to the stack on every access (measured: a hexahedron's volume 7x slower).


@njit(**IJIT)
def _box(b, q):
    """One more point ``q`` into ``b = (lo, hi, sum)``."""
    lo, hi, c = b
    lo = (min(lo[0], q[0]), min(lo[1], q[1]), min(lo[2], q[2]))
    hi = (max(hi[0], q[0]), max(hi[1], q[1]), max(hi[2], q[2]))
    return lo, hi, add(c, q)


@njit(**IJIT)
def _box_scale(b, k):
    lo, hi, c = b
    x = c[0]
    c = div(c, like(x, k))
    s = length(sub(hi, lo))
    if s < like(x, DBL_MIN):
        zero = like(x, 0.0)
        return (zero, zero, zero), like(x, 1.0)
    return c, s


@njit(**IJIT)
def scaling4(p):
    """``elem_scaling`` of 4 points ``p``: ``(centroid, bounding-box diagonal)``, ``(0, 1)``
    when the diagonal is below ``DBL_MIN``."""
    b = _box((p[0], p[0], p[0]), p[1])
    return _box_scale(_box(_box(b, p[2]), p[3]), 4)


@njit(**IJIT)
def scaling6(p):
    b = _box(_box((p[0], p[0], p[0]), p[1]), p[2])
    return _box_scale(_box(_box(_box(b, p[3]), p[4]), p[5]), 6)


@njit(**IJIT)
def scaling8(p):
    b = _box(_box(_box((p[0], p[0], p[0]), p[1]), p[2]), p[3])
    return _box_scale(_box(_box(_box(_box(b, p[4]), p[5]), p[6]), p[7]), 8)


@njit(**IJIT)
def clip(v):
    """``v > 0 ? fmin(v, DBL_MAX) : fmax(v, -DBL_MAX)``: NaN gives ``-DBL_MAX``."""
    big = like(v, DBL_MAX)
    if v > like(v, 0.0):
        return v if v < big else big
    return v if v > -big else -big


@njit(**IJIT)
def fix_range(v):
    """``V_TetMetric.cpp``'s ``fix_range``: NaN and ``>= DBL_MAX`` give ``DBL_MAX``."""
    big = like(v, DBL_MAX)
    if v != v or v >= big:
        return big
    return v if v > -big else -big


@njit(**IJIT)
def fmin(a, b):
    """C's ``fmin``: the other argument when one is NaN."""
    if a != a:
        return b
    return a if a < b or b != b else b


@njit(**IJIT)
def fmax(a, b):
    if a != a:
        return b
    return a if a > b or b != b else b


@njit(**IJIT)
def tmax(a, b):
    """C's ``a > b ? a : b``."""
    return a if a > b else b


@njit(**IJIT)
def tmin(a, b):
    """C's ``a < b ? a : b``."""
    return a if a < b else b


@njit(**IJIT)
def valid(x):
    """``acos(x)`` is a number."""
    return x >= like(x, -1.0) and x <= like(x, 1.0)


@njit(**IJIT)
def tmin_cos(mx, x):
    """The cosine whose angle C's ``m < a ? m : a`` keeps (``mx``, ``x``: cosines of ``m``,
    ``a``; an invalid cosine stands for a NaN angle)."""
    return mx if valid(mx) and valid(x) and mx > x else x


@njit(**IJIT)
def tmax_cos(mx, x):
    """The cosine of C's ``m > a ? m : a``."""
    return mx if valid(mx) and valid(x) and mx < x else x


@njit(**IJIT)
def _fold_cos(lo, hi, y):
    """One more angle ``acos(y)`` into C's ternary min and max folds (as cosines)."""
    return tmin_cos(lo, y), tmax_cos(hi, y)


@njit(**IJIT)
def _skip_nan_cos(lo, hi, y):
    """One more angle ``acos(y)`` into folds that skip NaN (``if (a < min) min = a`` and
    ``fmin``): ``lo``/``hi`` the cosines of the smallest and largest angle so far, ``lo``
    starting below -1 (no angle yet: 360), ``hi`` at 1 (angle 0)."""
    if valid(y):
        return (y if y > lo else lo), (y if y < hi else hi)
    return lo, hi


@njit(**IJIT)
def triple_jacobian(a, b, c):
    """``a . (b x c)``."""
    return dot(a, cross(b, c))


@njit(**IJIT)
def two_thirds(x):
    """``pow(x, 2/3)`` for ``x > 0``."""
    c = cbrt(x)
    return c * c


# --- tetrahedra ------------------------------------------------------------------------


@njit(**IJIT)
def tet_jacobian(p):
    return triple_jacobian(sub(p[3], p[0]), sub(p[0], p[2]), sub(p[1], p[0]))


@njit(**IJIT)
def tet_volume(p):
    x = triple_jacobian(sub(p[3], p[0]), sub(p[1], p[0]), sub(p[2], p[0]))
    return x / like(x, 6.0)


@njit(**IJIT)
def tet_scaled_jacobian(p):
    s = scaling4(p)[1]
    side0 = div(sub(p[1], p[0]), s)
    side1 = div(sub(p[2], p[1]), s)
    side2 = div(sub(p[0], p[2]), s)
    side3 = div(sub(p[3], p[0]), s)
    side4 = div(sub(p[3], p[1]), s)
    side5 = div(sub(p[3], p[2]), s)
    jacobi = triple_jacobian(side3, side2, side0)
    l0, l1, l2 = dot(side0, side0), dot(side1, side1), dot(side2, side2)
    l3, l4, l5 = dot(side3, side3), dot(side4, side4), dot(side5, side5)
    best = l0 * l2 * l3
    q = l0 * l1 * l4
    best = q if q > best else best
    q = l1 * l2 * l5
    best = q if q > best else best
    q = l3 * l4 * l5
    best = q if q > best else best
    lp = math.sqrt(best)
    aj = abs(jacobi)
    lp = aj if lp < aj else lp
    if lp < like(s, DBL_MIN):
        return like(s, DBL_MAX)
    return like(s, SQRT2) * jacobi / lp


@njit(**IJIT)
def tet_aspect_ratio(p):
    s = scaling4(p)[1]
    ab = div(sub(p[1], p[0]), s)
    ac = div(sub(p[2], p[0]), s)
    ad = div(sub(p[3], p[0]), s)
    det = triple_jacobian(ab, ac, ad)
    if abs(det) < like(s, DBL_MIN):
        return like(s, DBL_MAX)
    bc = div(sub(p[2], p[1]), s)
    bd = div(sub(p[3], p[1]), s)
    cd = div(sub(p[3], p[2]), s)
    ab2, bc2, ac2 = dot(ab, ab), dot(bc, bc), dot(ac, ac)
    ad2, bd2, cd2 = dot(ad, ad), dot(bd, bd), dot(cd, cd)
    A = ab2 if ab2 > bc2 else bc2
    B = ac2 if ac2 > ad2 else ad2
    C = bd2 if bd2 > cd2 else cd2
    D = A if A > B else B
    hm = math.sqrt(D) if D > C else math.sqrt(C)
    A = length(cross(ab, bc))
    B = length(cross(ab, ad))
    C = length(cross(ac, ad))
    D = length(cross(bc, cd))
    return fix_range(like(s, SQRT6 / 12.0) * hm * (A + B + C + D) / abs(det))


@njit(**IJIT)
def tet_condition(p):
    s = scaling4(p)[1]
    side0 = div(sub(p[1], p[0]), s)
    side2 = div(sub(p[0], p[2]), s)
    side3 = div(sub(p[3], p[0]), s)
    m2, three = like(s, -2.0), like(s, 3.0)
    c1 = side0
    c2 = div(sub((m2 * side2[0], m2 * side2[1], m2 * side2[2]), side0), like(s, SQRT3))
    t = add((three * side3[0], three * side3[1], three * side3[2]), side2)
    c3 = div(sub(t, side0), like(s, SQRT6))
    term1 = dot(c1, c1) + dot(c2, c2) + dot(c3, c3)
    x12, x23, x13 = cross(c1, c2), cross(c2, c3), cross(c1, c3)
    term2 = dot(x12, x12) + dot(x23, x23) + dot(x13, x13)
    det = triple_jacobian(c1, c2, c3)
    if abs(det) <= like(s, DBL_MIN):
        return like(s, DBL_MAX)
    return math.sqrt(term1) * math.sqrt(term2) / (three * det)


@njit(**IJIT)
def _sort2(a, b):
    return (a, b) if a < b else (b, a)


@njit(**IJIT)
def tet_edge_ratio(p):
    s = scaling4(p)[1]
    a = div(sub(p[1], p[0]), s)
    b = div(sub(p[2], p[1]), s)
    c = div(sub(p[0], p[2]), s)
    d = div(sub(p[3], p[0]), s)
    e = div(sub(p[3], p[1]), s)
    f = div(sub(p[3], p[2]), s)
    mab, Mab = _sort2(dot(a, a), dot(b, b))
    mcd, Mcd = _sort2(dot(c, c), dot(d, d))
    mef, Mef = _sort2(dot(e, e), dot(f, f))
    m2 = mab if mab < mcd else mcd
    m2 = m2 if m2 < mef else mef
    if m2 < like(s, DBL_MIN):
        return like(s, DBL_MAX)
    M2 = Mab if Mab > Mcd else Mcd
    M2 = M2 if M2 > Mef else Mef
    return fix_range(math.sqrt(M2 / m2))


@njit(**IJIT)
def tet_shape(p):
    s = scaling4(p)[1]
    e0 = div(sub(p[1], p[0]), s)
    e1 = div(sub(p[0], p[2]), s)
    e2 = div(sub(p[3], p[0]), s)
    jac = triple_jacobian(e2, e1, e0)
    zero = like(s, 0.0)
    if jac < like(s, DBL_MIN):
        return zero
    num = like(s, 3.0) * two_thirds(like(s, SQRT2) * jac)
    den = like(s, 1.5) * (dot(e0, e0) + dot(e1, e1) + dot(e2, e2)) - (
        dot(e0, neg(e1)) + dot(neg(e1), e2) + dot(e2, e0)
    )
    if den < like(s, DBL_MIN):
        return zero
    shape = num / den
    return fix_range(zero if shape < zero else shape)


@njit(**IJIT)
def _unit(p, i, j):
    return normalize(sub(p[j], p[i]))[0]


@njit(**IJIT)
def tet_equiangle_skew(p):
    ab, ac, ad = _unit(p, 0, 1), _unit(p, 0, 2), _unit(p, 0, 3)
    bc, bd, cd = _unit(p, 1, 2), _unit(p, 1, 3), _unit(p, 2, 3)
    abc = normalize(cross(bc, ab))[0]
    abd = normalize(cross(ab, ad))[0]
    acd = normalize(cross(cd, ad))[0]
    bcd = normalize(cross(bc, cd))[0]
    # Dihedral angles acos(-(n_i . n_j)), folded with C's ternaries (NaN kept as Verdict).
    x = -dot(abc, abd)
    lo, hi = _fold_cos(x, x, -dot(abc, acd))
    lo, hi = _fold_cos(lo, hi, -dot(abc, bcd))
    lo, hi = _fold_cos(lo, hi, -dot(abd, acd))
    lo, hi = _fold_cos(lo, hi, -dot(abd, bcd))
    lo, hi = _fold_cos(lo, hi, -dot(acd, bcd))
    coeff = like(x, NORMAL_COEFF)
    theta = like(x, THETA)
    d_max = (acos(hi) * coeff - theta) / (like(x, 180.0) - theta)
    d_min = (theta - acos(lo) * coeff) / theta
    # Face angles: Verdict's `if (a < min)` folds skip NaN; min starts at 360, max at 0.
    lo_x, hi_x = _skip_nan_cos(like(x, -2.0), like(x, 1.0), -dot(ab, bc))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(bc, ac))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(ac, ab))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, -dot(ab, bd))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(bd, ad))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(ad, ab))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, -dot(bc, cd))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(cd, bd))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(bd, bc))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(ad, cd))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, -dot(cd, ac))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, dot(ac, ad))
    small = like(x, 360.0) if lo_x < like(x, -1.0) else acos(lo_x)
    s_max = (acos(hi_x) * coeff - like(x, 60.0)) / like(x, 120.0)
    s_min = (like(x, 60.0) - small * coeff) / like(x, 60.0)
    out = d_min if d_min > d_max else d_max
    out = out if out > s_min else s_min
    return out if out > s_max else s_max


# --- triangle and quad faces -----------------------------------------------------------


@njit(**IJIT)
def interior_angle(a, b):
    """``VerdictVector::interior_angle`` in degrees. Branch-free (selects), as the face
    helpers below: so that the loops over a block's lanes vectorize."""
    l1 = length(a)
    l2 = length(b)
    one, zero = like(l1, 1.0), like(l1, 0.0)
    c = dot(a, b) / (l1 * l2) if (l1 > zero) & (l2 > zero) else zero
    c = one if (c > one) & (c < like(l1, 1.0001)) else c
    c = -one if (c < -one) & (c > like(l1, -1.0001)) else c
    rad = acos(c)
    rad = rad if valid(c) else zero
    return (rad * like(l1, 180.0)) / like(l1, PI)


@njit(**IJIT)
def tri_angle(p0, p1, p2, largest):
    """``tri_minimum_angle`` (``largest=False``) or ``tri_maximum_angle``: the angle opposite
    the shortest (longest) side."""
    s0, s1, s2 = sub(p1, p0), sub(p2, p1), sub(p2, p0)
    l0, l1, l2 = dot(s0, s0), dot(s1, s1), dot(s2, s2)
    zero = like(l0, 0.0)
    one = (l1 > l0) if largest else (l1 < l0)
    lp = l1 if one else l0
    two = (l2 > lp) if largest else (l2 < lp)
    # the angle opposite side 0 is (s2, s1), opposite 1 (s0, s2), opposite 2 (s0, -s1)
    u = s0 if one or two else s2
    v = neg(s1) if two else (s2 if one else s1)
    a = clip(interior_angle(u, v))
    return zero if (l0 == zero) | (l1 == zero) | (l2 == zero) else a


@njit(**IJIT)
def tri_equiangle_skew(p0, p1, p2):
    lo = tri_angle(p0, p1, p2, False)
    hi = tri_angle(p0, p1, p2, True)
    s_max = (hi - like(lo, 60.0)) / like(lo, 120.0)
    s_min = (like(lo, 60.0) - lo) / like(lo, 60.0)
    return s_max if s_max > s_min else s_min


@njit(**IJIT)
def quad_any_negative_area(q0, q1, q2, q3):
    """Whether a ``signed_corner_areas`` entry of the quad is negative."""
    e0, e1, e2, e3 = sub(q1, q0), sub(q2, q1), sub(q3, q2), sub(q0, q3)
    unit = normalize(cross(sub(e0, e2), sub(e1, e3)))[0]
    zero = like(e0[0], 0.0)
    return (
        (dot(unit, cross(e3, e0)) < zero)
        | (dot(unit, cross(e0, e1)) < zero)
        | (dot(unit, cross(e1, e2)) < zero)
        | (dot(unit, cross(e2, e3)) < zero)
    )


@njit(**IJIT)
def quad_min_max_angle(q0, q1, q2, q3):
    """``quad_minimum_maximum_angle``: ``(min, max)`` corner angles in degrees."""
    e0, e1, e2, e3 = sub(q1, q0), sub(q2, q1), sub(q3, q2), sub(q0, q3)
    L0, L1, L2, L3 = length(e0), length(e1), length(e2), length(e3)
    # fmin/fmax folds over the angles skip NaN: min starts at 360 (radians), max at 0.
    lo_x, hi_x = _skip_nan_cos(like(L0, -2.0), like(L0, 1.0), -dot(e0, e1) / (L0 * L1))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, -dot(e1, e2) / (L1 * L2))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, -dot(e2, e3) / (L2 * L3))
    lo_x, hi_x = _skip_nan_cos(lo_x, hi_x, -dot(e3, e0) / (L3 * L0))
    small = like(L0, 360.0) if lo_x < like(L0, -1.0) else acos(lo_x)
    deg, pi = like(L0, 180.0), like(L0, PI)
    hi = acos(hi_x) * deg / pi
    lo = small * deg / pi
    big = like(L0, DBL_MAX)
    lo = fmax(lo, -big)
    hi = like(L0, 360.0) - hi if quad_any_negative_area(q0, q1, q2, q3) else hi
    hi = fmax(hi, -big)
    tiny = like(L0, DBL_MIN)
    short = (L0 <= tiny) | (L1 <= tiny) | (L2 <= tiny) | (L3 <= tiny)
    lo = like(L0, 360.0) if short else lo
    hi = like(L0, 0.0) if short else hi
    # a collapsed quad (its last two nodes equal) is measured as the triangle
    collapsed = (q3[0] == q2[0]) & (q3[1] == q2[1]) & (q3[2] == q2[2])
    lo = tri_angle(q0, q1, q2, False) if collapsed else lo
    hi = tri_angle(q0, q1, q2, True) if collapsed else hi
    return lo, hi


@njit(**IJIT)
def quad_equiangle_skew(q0, q1, q2, q3):
    lo, hi = quad_min_max_angle(q0, q1, q2, q3)
    ninety = like(lo, 90.0)
    s_max = (hi - ninety) / ninety
    s_min = (ninety - lo) / ninety
    return s_max if s_max > s_min else s_min


@njit(**IJIT)
def quad_shape(q0, q1, q2, q3):
    e0, e1, e2, e3 = sub(q1, q0), sub(q2, q1), sub(q3, q2), sub(q0, q3)
    unit = normalize(cross(sub(e0, e2), sub(e1, e3)))[0]
    a0, a1 = dot(unit, cross(e3, e0)), dot(unit, cross(e0, e1))
    a2, a3 = dot(unit, cross(e1, e2)), dot(unit, cross(e2, e3))
    s = scaling4((q0, q1, q2, q3))[1]
    e0, e1, e2, e3 = div(e0, s), div(e1, s), div(e2, s), div(e3, s)
    s2 = s * s
    a0, a1, a2, a3 = a0 / s2, a1 / s2, a2 / s2, a3 / s2
    l0, l1, l2, l3 = dot(e0, e0), dot(e1, e1), dot(e2, e2), dot(e3, e3)
    tiny, zero = like(s, DBL_MIN), like(s, 0.0)
    if l0 <= tiny or l1 <= tiny or l2 <= tiny or l3 <= tiny:
        return zero
    m = like(s, DBL_MAX)
    m = fmin(a0 / (l0 + l3), m)
    m = fmin(a1 / (l1 + l0), m)
    m = fmin(a2 / (l2 + l1), m)
    m = fmin(a3 / (l3 + l2), m)
    m = m * like(s, 2.0)
    return clip(zero if m < tiny else m)


# --- pyramids --------------------------------------------------------------------------


@njit(**IJIT)
def _tet(p, a, b, c, d):
    return (p[a], p[b], p[c], p[d])


@njit(**IJIT)
def pyramid_volume(p):
    c = div(add(add(add(p[0], p[1]), p[2]), p[3]), like(p[0][0], 4.0))
    v = tet_volume((p[0], p[1], c, p[4]))
    v = v + tet_volume((p[1], p[2], c, p[4]))
    v = v + tet_volume((p[2], p[3], c, p[4]))
    return v + tet_volume((p[3], p[0], c, p[4]))


@njit(**IJIT)
def pyramid_jacobian(p):
    j1 = tet_jacobian(_tet(p, 0, 1, 2, 4))
    j2 = tet_jacobian(_tet(p, 0, 2, 3, 4))
    j3 = tet_jacobian(_tet(p, 0, 1, 3, 4))
    j4 = tet_jacobian(_tet(p, 1, 2, 3, 4))
    a = j1 if j1 < j2 else j2
    b = j3 if j3 < j4 else j4
    return a if a < b else b


@njit(**IJIT)
def pyramid_scaled_jacobian(p):
    s0 = tet_scaled_jacobian(_tet(p, 0, 1, 2, 4))
    s1 = tet_scaled_jacobian(_tet(p, 0, 2, 3, 4))
    s2 = tet_scaled_jacobian(_tet(p, 0, 1, 3, 4))
    s3 = tet_scaled_jacobian(_tet(p, 1, 2, 3, 4))
    m = fmin(s0, fmin(s1, fmin(s2, s3)))
    one = like(m, 1.0)
    if m <= like(m, 0.0):
        return like(m, 0.0)
    m2 = m * like(m, 2.0) / like(m, SQRT2)
    return m2 if m2 < one else one - (m2 - one)


@njit(**IJIT)
def _len2(a, b):
    """``|b - a|^2``."""
    e = sub(b, a)
    return dot(e, e)


@njit(**IJIT)
def pyramid_shape(p):
    s1 = quad_shape(p[0], p[1], p[2], p[3])
    zero = like(s1, 0.0)
    if s1 == zero:
        return zero
    centroid = div(add(add(add(p[0], p[1]), p[2]), p[3]), like(s1, 4.0))
    normal = cross(sub(p[1], p[0]), sub(p[3], p[0]))
    pq = sub(p[4], centroid)
    dist = dot(pq, normal) / length(normal)
    cos = dist / length(pq)
    if dist <= zero or cos <= zero:
        return zero
    big = fmin(_len2(p[0], p[1]), _len2(p[1], p[2]))
    big = fmax(fmax(fmax(big, _len2(p[2], p[3])), _len2(p[3], p[0])), _len2(p[0], p[4]))
    big = fmax(fmax(fmax(big, _len2(p[1], p[4])), _len2(p[2], p[4])), _len2(p[3], p[4]))
    longest = math.sqrt(big) * like(s1, SQRT2 / 2.0)
    d = dist / longest if dist < longest else longest / dist
    return s1 * cos * d


@njit(**IJIT)
def pyramid_equiangle_skew(p):
    out = quad_equiangle_skew(p[0], p[1], p[2], p[3])
    out = tmax(out, tri_equiangle_skew(p[0], p[1], p[4]))
    out = tmax(out, tri_equiangle_skew(p[1], p[2], p[4]))
    out = tmax(out, tri_equiangle_skew(p[2], p[3], p[4]))
    return tmax(out, tri_equiangle_skew(p[3], p[0], p[4]))


# --- wedges ----------------------------------------------------------------------------

#: ``(corner, vec1 head, vec2 head, vec3 head)``: ``J = vec2 . (vec1 x vec3)``.
WEDGE_CORNERS = (
    (0, 1, 3, 2),
    (1, 2, 4, 0),
    (2, 0, 5, 1),
    (3, 0, 4, 5),
    (4, 1, 5, 3),
    (5, 3, 4, 2),
)


@njit(**IJIT)
def _wedge_corner(p, c, a, b, d):
    """``(vec1, vec2, vec3)`` of a wedge corner: ``p[a], p[b], p[d]`` minus ``p[c]``."""
    return sub(p[a], p[c]), sub(p[b], p[c]), sub(p[d], p[c])


@njit(**IJIT)
def _wedge_jac(p, c, a, b, d):
    v1, v2, v3 = _wedge_corner(p, c, a, b, d)
    return triple_jacobian(v2, v1, v3)


@njit(**IJIT)
def wedge_jacobian(p):
    m = _wedge_jac(p, 0, 1, 3, 2)
    m = fmin(_wedge_jac(p, 1, 2, 4, 0), m)
    m = fmin(_wedge_jac(p, 2, 0, 5, 1), m)
    m = fmin(_wedge_jac(p, 3, 0, 4, 5), m)
    m = fmin(_wedge_jac(p, 4, 1, 5, 3), m)
    return clip(fmin(_wedge_jac(p, 5, 3, 4, 2), m))


@njit(**IJIT)
def _wedge_sj(p, c, a, b, d):
    v1, v2, v3 = _wedge_corner(p, c, a, b, d)
    return triple_jacobian(v2, v1, v3) / math.sqrt(dot(v1, v1) * dot(v2, v2) * dot(v3, v3))


@njit(**IJIT)
def wedge_scaled_jacobian(p):
    m = _wedge_sj(p, 0, 1, 3, 2)
    m = fmin(_wedge_sj(p, 1, 2, 4, 0), m)
    m = fmin(_wedge_sj(p, 2, 0, 5, 1), m)
    m = fmin(_wedge_sj(p, 3, 0, 4, 5), m)
    m = fmin(_wedge_sj(p, 4, 1, 5, 3), m)
    m = fmin(_wedge_sj(p, 5, 3, 4, 2), m)
    return clip(m * like(m, 2 / SQRT3))


@njit(**IJIT)
def _wedge_shape(p, s, c, a, b, d, m):
    """``(min shape so far, the corner's Jacobian is above DBL_MIN)``."""
    v1, v2, v3 = _wedge_corner(p, c, a, b, d)
    v1, v2, v3 = div(v1, s), div(v2, s), div(v3, s)
    j = triple_jacobian(v2, v1, v3)
    nj = j * like(s, 2.0) / like(s, SQRT3)
    q = like(s, 3.0) * two_thirds(nj) / (dot(v1, v1) + dot(v2, v2) + dot(v3, v3))
    return fmin(q, m), j > like(s, DBL_MIN)


@njit(**IJIT)
def wedge_shape(p):
    s = scaling6(p)[1]
    zero, tiny = like(s, 0.0), like(s, DBL_MIN)
    m, ok0 = _wedge_shape(p, s, 0, 1, 3, 2, like(s, 1.0))
    m, ok1 = _wedge_shape(p, s, 1, 2, 4, 0, m)
    m, ok2 = _wedge_shape(p, s, 2, 0, 5, 1, m)
    m, ok3 = _wedge_shape(p, s, 3, 0, 4, 5, m)
    m, ok4 = _wedge_shape(p, s, 4, 1, 5, 3, m)
    m, ok5 = _wedge_shape(p, s, 5, 3, 4, 2, m)
    if not (ok0 and ok1 and ok2 and ok3 and ok4 and ok5):
        return zero
    return zero if m < tiny else m


@njit(**IJIT)
def tet_aspect_frobenius(p):
    s = scaling4(p)[1]
    u = div(sub(p[1], p[0]), s)
    v = div(sub(p[2], p[0]), s)
    w = div(sub(p[3], p[0]), s)
    den = triple_jacobian(u, v, w)
    den = den * den
    den = den * like(s, 2.0)
    den = like(s, 3.0) * cbrt(den)
    if den < like(s, DBL_MIN):
        return like(s, DBL_MAX)
    num = dot(u, u)
    num = num + dot(v, v)
    num = num + dot(w, w)
    num = num * like(s, 1.5)
    num = num - dot(v, u)
    num = num - dot(w, u)
    num = num - dot(w, v)
    return fix_range(num / den)


@njit(**IJIT)
def wedge_condition(p):
    a1 = tet_aspect_frobenius(_tet(p, 0, 1, 2, 3))
    a2 = tet_aspect_frobenius(_tet(p, 1, 2, 0, 4))
    a3 = tet_aspect_frobenius(_tet(p, 2, 0, 1, 5))
    a4 = tet_aspect_frobenius(_tet(p, 3, 5, 4, 0))
    a5 = tet_aspect_frobenius(_tet(p, 4, 3, 5, 1))
    a6 = tet_aspect_frobenius(_tet(p, 5, 4, 3, 2))
    m = fmax(a1, fmax(a2, fmax(a3, fmax(a4, fmax(a5, a6)))))
    if m >= like(m, DBL_MAX):
        return like(m, DBL_MAX)
    return fmax(m / like(m, 1.16477), like(m, 1.0))


@njit(**IJIT)
def _le_fold(hi, lo, x):
    """``wedge_edge_ratio``'s ``if (max <= x) max = x; if (x <= min) min = x``."""
    return (x if hi <= x else hi), (x if x <= lo else lo)


@njit(**IJIT)
def wedge_edge_ratio(p):
    hi = lo = _len2(p[0], p[1])
    hi, lo = _le_fold(hi, lo, _len2(p[1], p[2]))
    hi, lo = _le_fold(hi, lo, _len2(p[2], p[0]))
    hi, lo = _le_fold(hi, lo, _len2(p[3], p[4]))
    hi, lo = _le_fold(hi, lo, _len2(p[4], p[5]))
    hi, lo = _le_fold(hi, lo, _len2(p[5], p[3]))
    hi, lo = _le_fold(hi, lo, _len2(p[0], p[3]))
    hi, lo = _le_fold(hi, lo, _len2(p[1], p[4]))
    hi, lo = _le_fold(hi, lo, _len2(p[2], p[5]))
    r = math.sqrt(hi / lo)
    if r != r:
        return like(r, DBL_MAX)
    if r < like(r, 1.0):
        return like(r, 1.0)
    return fmin(r, like(r, DBL_MAX))


@njit(**IJIT)
def _center4(p, a, b, c, d):
    return div(add(add(add(p[a], p[b]), p[c]), p[d]), like(p[0][0], 4.0))


@njit(**IJIT)
def wedge_volume(p):
    c0 = _center4(p, 0, 1, 3, 4)
    c1 = _center4(p, 1, 2, 4, 5)
    c2 = _center4(p, 2, 0, 3, 5)
    v = tet_volume((p[0], p[3], c0, c2))
    v = v + tet_volume((p[1], p[4], c1, c0))
    v = v + tet_volume((p[2], p[5], c2, c1))
    v = v + tet_volume((c0, c2, c1, p[0]))
    v = v + tet_volume((p[1], c0, c1, p[0]))
    v = v + tet_volume((p[2], p[1], c1, p[0]))
    v = v + tet_volume((p[2], c1, c2, p[0]))
    v = v + tet_volume((c0, c1, c2, p[3]))
    v = v + tet_volume((p[5], c2, c1, p[3]))
    v = v + tet_volume((p[4], p[5], c1, p[3]))
    return v + tet_volume((p[4], c1, c0, p[3]))


@njit(**IJIT)
def wedge_equiangle_skew(p):
    out = tmax(tri_equiangle_skew(p[0], p[1], p[2]), tri_equiangle_skew(p[3], p[4], p[5]))
    out = tmax(out, quad_equiangle_skew(p[0], p[1], p[4], p[3]))
    out = tmax(out, quad_equiangle_skew(p[1], p[2], p[5], p[4]))
    return tmax(out, quad_equiangle_skew(p[2], p[0], p[3], p[5]))


# --- hexahedra -------------------------------------------------------------------------

#: ``(corner, xxi head, xet head, xze head)``: ``J = xxi . (xet x xze)``.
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


@njit(**IJIT)
def hex_scaled_points(p):
    """``apply_elem_scaling_on_points``: ``(p - centroid) / diagonal``."""
    c, s = scaling8(p)
    return (
        div(sub(p[0], c), s),
        div(sub(p[1], c), s),
        div(sub(p[2], c), s),
        div(sub(p[3], c), s),
        div(sub(p[4], c), s),
        div(sub(p[5], c), s),
        div(sub(p[6], c), s),
        div(sub(p[7], c), s),
    )


@njit(**IJIT)
def _efg_sum(p, a, b, c, d, e, f, g, h):
    return add(add(add(sub(p[a], p[b]), sub(p[c], p[d])), sub(p[e], p[f])), sub(p[g], p[h]))


@njit(**IJIT)
def hex_efg(p):
    """``calc_hex_efg`` 1, 2, 3: the principal axes at the centre."""
    return (
        _efg_sum(p, 1, 0, 2, 3, 5, 4, 6, 7),
        _efg_sum(p, 2, 0, 3, 1, 6, 4, 7, 5),
        _efg_sum(p, 4, 0, 5, 1, 6, 2, 7, 3),
    )


@njit(**IJIT)
def _hex_frame(p, c, a, b, d):
    """``(xxi, xet, xze)`` at hexahedron corner ``c``: ``p[a], p[b], p[d]`` minus ``p[c]``."""
    return sub(p[a], p[c]), sub(p[b], p[c]), sub(p[d], p[c])


@njit(**IJIT)
def _hex_jac(p, c, a, b, d, m):
    xxi, xet, xze = _hex_frame(p, c, a, b, d)
    return tmin(triple_jacobian(xxi, xet, xze), m)


@njit(**IJIT)
def hex_jacobian(p):
    xxi, xet, xze = hex_efg(p)
    j = triple_jacobian(xxi, xet, xze) / like(xxi[0], 64.0)
    m = tmin(j, like(j, DBL_MAX))
    m = _hex_jac(p, 0, 1, 3, 4, m)
    m = _hex_jac(p, 1, 2, 0, 5, m)
    m = _hex_jac(p, 2, 3, 1, 6, m)
    m = _hex_jac(p, 3, 0, 2, 7, m)
    m = _hex_jac(p, 4, 7, 5, 0, m)
    m = _hex_jac(p, 5, 4, 6, 1, m)
    m = _hex_jac(p, 6, 5, 7, 2, m)
    m = _hex_jac(p, 7, 6, 4, 3, m)
    return clip(m)


@njit(**IJIT)
def _norm_jac(xxi, xet, xze, m, short):
    """One frame of ``hex_scaled_jacobian``: ``(new minimum, a length below DBL_MIN yet)``."""
    j = triple_jacobian(xxi, xet, xze)
    l1, l2, l3 = dot(xxi, xxi), dot(xet, xet), dot(xze, xze)
    tiny = like(j, DBL_MIN)
    q = j / math.sqrt(l1 * l2 * l3)
    return tmin(q, m), short or l1 <= tiny or l2 <= tiny or l3 <= tiny


@njit(**IJIT)
def _hex_sj(p, c, a, b, d, m, short):
    xxi, xet, xze = _hex_frame(p, c, a, b, d)
    return _norm_jac(xxi, xet, xze, m, short)


@njit(**IJIT)
def hex_scaled_jacobian(p):
    p = hex_scaled_points(p)
    xxi, xet, xze = hex_efg(p)
    m, short = _norm_jac(xxi, xet, xze, like(xxi[0], DBL_MAX), False)
    m, short = _hex_sj(p, 0, 1, 3, 4, m, short)
    m, short = _hex_sj(p, 1, 2, 0, 5, m, short)
    m, short = _hex_sj(p, 2, 3, 1, 6, m, short)
    m, short = _hex_sj(p, 3, 0, 2, 7, m, short)
    m, short = _hex_sj(p, 4, 7, 5, 0, m, short)
    m, short = _hex_sj(p, 5, 4, 6, 1, m, short)
    m, short = _hex_sj(p, 6, 5, 7, 2, m, short)
    m, short = _hex_sj(p, 7, 6, 4, 3, m, short)
    if short:
        return like(m, DBL_MAX)
    return clip(m)


@njit(**IJIT)
def _hex_shape(p, c, a, b, d, m, ok):
    """One corner of ``hex_shape``: ``(min shape, every Jacobian above DBL_MIN yet)``."""
    xxi, xet, xze = _hex_frame(p, c, a, b, d)
    det = triple_jacobian(xxi, xet, xze)
    shape = like(det, 3.0) * two_thirds(det) / (dot(xxi, xxi) + dot(xet, xet) + dot(xze, xze))
    return tmin(shape, m), ok and det > like(det, DBL_MIN)


@njit(**IJIT)
def hex_shape(p):
    p = hex_scaled_points(p)
    zero = like(p[0][0], 0.0)
    m, ok = like(zero, 1.0), True
    m, ok = _hex_shape(p, 0, 1, 3, 4, m, ok)
    m, ok = _hex_shape(p, 1, 2, 0, 5, m, ok)
    m, ok = _hex_shape(p, 2, 3, 1, 6, m, ok)
    m, ok = _hex_shape(p, 3, 0, 2, 7, m, ok)
    m, ok = _hex_shape(p, 4, 7, 5, 0, m, ok)
    m, ok = _hex_shape(p, 5, 4, 6, 1, m, ok)
    m, ok = _hex_shape(p, 6, 5, 7, 2, m, ok)
    m, ok = _hex_shape(p, 7, 6, 4, 3, m, ok)
    if not ok:
        return zero
    return clip(zero if m <= like(zero, DBL_MIN) else m)


@njit(**IJIT)
def _hex_cond(p, c, a, b, d):
    """``condition_comp`` at one corner."""
    xxi, xet, xze = _hex_frame(p, c, a, b, d)
    det = triple_jacobian(xxi, xet, xze)
    term1 = dot(xxi, xxi) + dot(xet, xet) + dot(xze, xze)
    x, y, z = cross(xxi, xet), cross(xet, xze), cross(xze, xxi)
    q = math.sqrt(term1 * (dot(x, x) + dot(y, y) + dot(z, z))) / det
    return like(det, DBL_MAX) if det <= like(det, DBL_MIN) else q


@njit(**IJIT)
def hex_condition(p):
    p = hex_scaled_points(p)
    cond = _hex_cond(p, 0, 1, 3, 4)
    cond = tmax(_hex_cond(p, 1, 2, 0, 5), cond)
    cond = tmax(_hex_cond(p, 2, 3, 1, 6), cond)
    cond = tmax(_hex_cond(p, 3, 0, 2, 7), cond)
    cond = tmax(_hex_cond(p, 4, 7, 5, 0), cond)
    cond = tmax(_hex_cond(p, 5, 4, 6, 1), cond)
    cond = tmax(_hex_cond(p, 6, 5, 7, 2), cond)
    cond = tmax(_hex_cond(p, 7, 6, 4, 3), cond)
    big = like(cond, DBL_MAX)
    if cond >= big:
        return big
    if cond <= -big:
        return -big
    return cond / like(cond, 3.0)


@njit(**IJIT)
def hex_skew(p):
    p = hex_scaled_points(p)
    e1, e2, e3 = hex_efg(p)
    e1, n1 = normalize(e1)
    e2, n2 = normalize(e2)
    e3, n3 = normalize(e3)
    tiny = like(n1, DBL_MIN)
    if n1 <= tiny or n2 <= tiny or n3 <= tiny:
        return like(n1, DBL_MAX)
    return clip(fmax(abs(dot(e1, e2)), fmax(abs(dot(e1, e3)), abs(dot(e2, e3)))))


@njit(**IJIT)
def _edge2(p, a, b, s):
    e = div(sub(p[b], p[a]), s)
    return dot(e, e)


@njit(**IJIT)
def hex_edge_ratio(p):
    s = scaling8(p)[1]
    mab, Mab = _sort2(_edge2(p, 0, 1, s), _edge2(p, 1, 2, s))
    mcd, Mcd = _sort2(_edge2(p, 2, 3, s), _edge2(p, 3, 0, s))
    mef, Mef = _sort2(_edge2(p, 4, 5, s), _edge2(p, 5, 6, s))
    mgh = _sort2(_edge2(p, 6, 7, s), _edge2(p, 7, 4, s))[0]
    mij = _sort2(_edge2(p, 0, 4, s), _edge2(p, 1, 5, s))[0]
    mkl = _sort2(_edge2(p, 2, 6, s), _edge2(p, 3, 7, s))[0]
    m2 = tmin(tmin(tmin(tmin(tmin(mab, mcd), mef), mgh), mij), mkl)
    if m2 < like(s, DBL_MIN):
        return like(s, DBL_MAX)
    # Verdict recomputes its longest edge from the first six edges only (docs/spec.md §9.2).
    M2 = tmax(tmax(Mab, Mcd), Mef)
    return clip(math.sqrt(M2 / m2))


@njit(**IJIT)
def _hex_face_volume(p, hc, a, b, c, d, v):
    """``v`` plus the four tets of face ``(a, b, c, d)`` in ``hex_volume``'s order."""
    fc = add(add(add(p[a], p[b]), p[c]), p[d])
    q4, six = like(v, 0.25), like(v, 6.0)
    s4 = sub(hc, (fc[0] * q4, fc[1] * q4, fc[2] * q4))
    s0, s1, s2, s3 = sub(hc, p[a]), sub(hc, p[b]), sub(hc, p[c]), sub(hc, p[d])
    v = v + triple_jacobian(s4, s1, s0) / six
    v = v + triple_jacobian(s4, s2, s1) / six
    v = v + triple_jacobian(s4, s3, s2) / six
    return v + triple_jacobian(s4, s0, s3) / six


@njit(**IJIT)
def hex_volume(p):
    x = p[0][0]
    hc = add(add(add(add(add(add(add(p[0], p[1]), p[2]), p[3]), p[4]), p[5]), p[6]), p[7])
    h8 = like(x, 0.125)
    hc = (hc[0] * h8, hc[1] * h8, hc[2] * h8)
    v = _hex_face_volume(p, hc, 0, 1, 5, 4, like(x, 0.0))
    v = _hex_face_volume(p, hc, 1, 2, 6, 5, v)
    v = _hex_face_volume(p, hc, 2, 3, 7, 6, v)
    v = _hex_face_volume(p, hc, 3, 0, 4, 7, v)
    v = _hex_face_volume(p, hc, 3, 2, 1, 0, v)
    return clip(_hex_face_volume(p, hc, 4, 5, 6, 7, v))


@njit(**IJIT)
def _hex_face_angles(p, a, b, c, d, lo, hi):
    x, y = quad_min_max_angle(p[a], p[b], p[c], p[d])
    return (x if x < lo else lo), (y if y > hi else hi)


@njit(**IJIT)
def hex_equiangle_skew(p):
    lo, hi = like(p[0][0], 360.0), like(p[0][0], 0.0)
    lo, hi = _hex_face_angles(p, 0, 1, 5, 4, lo, hi)
    lo, hi = _hex_face_angles(p, 1, 2, 6, 5, lo, hi)
    lo, hi = _hex_face_angles(p, 2, 3, 7, 6, lo, hi)
    lo, hi = _hex_face_angles(p, 3, 0, 4, 7, lo, hi)
    lo, hi = _hex_face_angles(p, 4, 5, 6, 7, lo, hi)
    lo, hi = _hex_face_angles(p, 3, 2, 1, 0, lo, hi)
    ninety = like(lo, 90.0)
    s_max = (hi - ninety) / ninety
    s_min = (ninety - lo) / ninety
    return s_max if s_max > s_min else s_min


# --- the kernels -----------------------------------------------------------------------


@njit(**JIT)
def gather(P, cells, start, m, rows):
    """Nodes of the cells ``start .. start + m - 1`` into ``rows`` (coordinate-major)."""
    for i in range(m):
        for j in range(cells.shape[1]):
            n = cells[start + i, j]
            for d in range(3):
                rows[3 * j + d, i] = P[n, d]


@njit(**IJIT)
def _lane(rows, j, i):
    return blocks.lane(rows, 3 * j, i)


@njit(**IJIT)
def tet_lanes(rows, i):
    return (_lane(rows, 0, i), _lane(rows, 1, i), _lane(rows, 2, i), _lane(rows, 3, i))


@njit(**IJIT)
def pyramid_lanes(rows, i):
    return (*tet_lanes(rows, i), _lane(rows, 4, i))


@njit(**IJIT)
def wedge_lanes(rows, i):
    return (*tet_lanes(rows, i), _lane(rows, 4, i), _lane(rows, 5, i))


@njit(**IJIT)
def hex_lanes(rows, i):
    return (*wedge_lanes(rows, i), _lane(rows, 6, i), _lane(rows, 7, i))


@njit(**JIT)
def fill_nan(out, s, start, m):
    for i in range(m):
        out[s, start + i] = np.nan


@njit(**PJIT)
def tet_metrics(P, cells, slots, out):
    """Verdict's metrics of the tets ``cells (N, 4)`` into ``out[slots[g]]`` (module doc)."""
    n = cells.shape[0]
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        rows = blocks.node_rows(4, P.dtype)
        gather(P, cells, start, m, rows)
        for g in range(len(METRICS)):
            s = slots[g]
            if s < 0:
                continue
            if g == SCALED_JACOBIAN:
                for i in range(m):
                    out[s, start + i] = tet_scaled_jacobian(tet_lanes(rows, i))
            elif g == SHAPE:
                for i in range(m):
                    out[s, start + i] = tet_shape(tet_lanes(rows, i))
            elif g == CONDITION:
                for i in range(m):
                    out[s, start + i] = tet_condition(tet_lanes(rows, i))
            elif g == ASPECT_RATIO:
                for i in range(m):
                    out[s, start + i] = tet_aspect_ratio(tet_lanes(rows, i))
            elif g == EDGE_RATIO:
                for i in range(m):
                    out[s, start + i] = tet_edge_ratio(tet_lanes(rows, i))
            elif g == VOLUME:
                for i in range(m):
                    out[s, start + i] = tet_volume(tet_lanes(rows, i))
            elif g == EQUIANGLE_SKEW:
                for i in range(m):
                    out[s, start + i] = tet_equiangle_skew(tet_lanes(rows, i))
            elif g == JACOBIAN:
                for i in range(m):
                    out[s, start + i] = tet_jacobian(tet_lanes(rows, i))
            else:
                fill_nan(out, s, start, m)


@njit(**PJIT)
def pyramid_metrics(P, cells, slots, out):
    """Verdict's metrics of the pyramids ``cells (N, 5)`` (module doc)."""
    n = cells.shape[0]
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        rows = blocks.node_rows(5, P.dtype)
        gather(P, cells, start, m, rows)
        for g in range(len(METRICS)):
            s = slots[g]
            if s < 0:
                continue
            if g == SCALED_JACOBIAN:
                for i in range(m):
                    out[s, start + i] = pyramid_scaled_jacobian(pyramid_lanes(rows, i))
            elif g == SHAPE:
                for i in range(m):
                    out[s, start + i] = pyramid_shape(pyramid_lanes(rows, i))
            elif g == VOLUME:
                for i in range(m):
                    out[s, start + i] = pyramid_volume(pyramid_lanes(rows, i))
            elif g == EQUIANGLE_SKEW:
                for i in range(m):
                    out[s, start + i] = pyramid_equiangle_skew(pyramid_lanes(rows, i))
            elif g == JACOBIAN:
                for i in range(m):
                    out[s, start + i] = pyramid_jacobian(pyramid_lanes(rows, i))
            else:
                fill_nan(out, s, start, m)


@njit(**PJIT)
def wedge_metrics(P, cells, slots, out):
    """Verdict's metrics of the wedges ``cells (N, 6)`` (module doc)."""
    n = cells.shape[0]
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        rows = blocks.node_rows(6, P.dtype)
        gather(P, cells, start, m, rows)
        for g in range(len(METRICS)):
            s = slots[g]
            if s < 0:
                continue
            if g == SCALED_JACOBIAN:
                for i in range(m):
                    out[s, start + i] = wedge_scaled_jacobian(wedge_lanes(rows, i))
            elif g == SHAPE:
                for i in range(m):
                    out[s, start + i] = wedge_shape(wedge_lanes(rows, i))
            elif g == CONDITION:
                for i in range(m):
                    out[s, start + i] = wedge_condition(wedge_lanes(rows, i))
            elif g == EDGE_RATIO:
                for i in range(m):
                    out[s, start + i] = wedge_edge_ratio(wedge_lanes(rows, i))
            elif g == VOLUME:
                for i in range(m):
                    out[s, start + i] = wedge_volume(wedge_lanes(rows, i))
            elif g == EQUIANGLE_SKEW:
                for i in range(m):
                    out[s, start + i] = wedge_equiangle_skew(wedge_lanes(rows, i))
            elif g == JACOBIAN:
                for i in range(m):
                    out[s, start + i] = wedge_jacobian(wedge_lanes(rows, i))
            else:
                fill_nan(out, s, start, m)


@njit(**PJIT)
def hex_metrics(P, cells, slots, out):
    """Verdict's metrics of the hexahedra ``cells (N, 8)`` (module doc)."""
    n = cells.shape[0]
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        rows = blocks.node_rows(8, P.dtype)
        gather(P, cells, start, m, rows)
        for g in range(len(METRICS)):
            s = slots[g]
            if s < 0:
                continue
            if g == SCALED_JACOBIAN:
                for i in range(m):
                    out[s, start + i] = hex_scaled_jacobian(hex_lanes(rows, i))
            elif g == SHAPE:
                for i in range(m):
                    out[s, start + i] = hex_shape(hex_lanes(rows, i))
            elif g == CONDITION:
                for i in range(m):
                    out[s, start + i] = hex_condition(hex_lanes(rows, i))
            elif g == SKEW:
                for i in range(m):
                    out[s, start + i] = hex_skew(hex_lanes(rows, i))
            elif g == EDGE_RATIO:
                for i in range(m):
                    out[s, start + i] = hex_edge_ratio(hex_lanes(rows, i))
            elif g == VOLUME:
                for i in range(m):
                    out[s, start + i] = hex_volume(hex_lanes(rows, i))
            elif g == EQUIANGLE_SKEW:
                for i in range(m):
                    out[s, start + i] = hex_equiangle_skew(hex_lanes(rows, i))
            elif g == JACOBIAN:
                for i in range(m):
                    out[s, start + i] = hex_jacobian(hex_lanes(rows, i))
            else:
                fill_nan(out, s, start, m)


#: The kernel of each cell type and its number of nodes.
KERNELS = {
    "tetra": (tet_metrics, 4),
    "pyramid": (pyramid_metrics, 5),
    "wedge": (wedge_metrics, 6),
    "hexahedron": (hex_metrics, 8),
}


def element_metrics(cell_type: str, P: np.ndarray, cells: np.ndarray, names) -> np.ndarray:
    """Verdict's metrics ``names`` (a sequence of :data:`METRICS` names) of the ``cell_type``
    cells ``cells (N, k)`` of the points ``P``: ``(len(names), N)`` in ``P``'s dtype (float32
    or float64), NaN for a metric Verdict does not define for the type."""
    kernel, k = KERNELS[cell_type]
    P = np.ascontiguousarray(P)
    if P.dtype not in (np.float32, np.float64):
        P = P.astype(np.float64)
    cells = np.ascontiguousarray(cells, dtype=np.int64).reshape(-1, k)
    slots = np.full(len(METRICS), -1, dtype=np.int64)
    for r, name in enumerate(names):
        slots[METRICS.index(name)] = r
    out = np.empty((len(names), len(cells)), dtype=P.dtype)
    if len(cells) and len(names):
        kernel(P, cells, slots, out)
    return out

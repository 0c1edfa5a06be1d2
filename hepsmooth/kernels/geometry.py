"""Inline geometric primitives on 3-tuples of floats (no arrays, no allocation).

Points are passed as ``(x, y, z)`` tuples so that LLVM keeps them in registers.
"""

from __future__ import annotations

import math

from numba import njit

from .floatmath import cbrt, like
from .jit import IJIT, JIT, PJIT, named  # noqa: F401  (re-exported: the kernels' options)

# Constants go through ``like`` so that float32 data is computed in float32 (twice the
# SIMD lanes) and float64 data exactly as before.


@njit(**IJIT)
def point(X, e, i):
    """Node ``i`` of element ``e`` of an ``(N, k, 3)`` array, as a tuple."""
    return (X[e, i, 0], X[e, i, 1], X[e, i, 2])


@njit(**IJIT)
def sub(p, q):
    return (p[0] - q[0], p[1] - q[1], p[2] - q[2])


@njit(**IJIT)
def add(p, q):
    return (p[0] + q[0], p[1] + q[1], p[2] + q[2])


@njit(**IJIT)
def scale(p, s):
    return (p[0] * s, p[1] * s, p[2] * s)


@njit(**IJIT)
def dot(p, q):
    return p[0] * q[0] + p[1] * q[1] + p[2] * q[2]


@njit(**IJIT)
def cross(p, q):
    return (
        p[1] * q[2] - p[2] * q[1],
        p[2] * q[0] - p[0] * q[2],
        p[0] * q[1] - p[1] * q[0],
    )


@njit(**IJIT)
def norm(p):
    return math.sqrt(dot(p, p))


@njit(**IJIT)
def triple(p, q, r):
    """``det[p, q, r] = p · (q × r)``."""
    return dot(p, cross(q, r))


@njit(**IJIT)
def scaled_normal(nrm, unit):
    """``ν = n / sqrt|n|`` (``unit=False``, docs/spec.md §1.2) or ``n / |n|`` (``unit=True``).

    A zero normal (degenerate face) gives ``ν = 0``: the node does not move; a normal
    whose squared length overflows gives NaN.
    """
    nn = dot(nrm, nrm)
    one = like(nn, 1.0)
    if nn == 0.0:
        return scale(nrm, nn)
    if unit:
        s = one / math.sqrt(nn)
    else:
        s = one / math.sqrt(math.sqrt(nn))
    # |n|^2 overflows first (float32: edges ~1e9 long): NaN, not a silent ν = 0.
    return scale(nrm, s if nn < like(nn, math.inf) else nn - nn)


@njit(**IJIT)
def tet_volume6(p0, p1, p2, p3):
    """Six times the signed volume of tet ``(p0, p1, p2, p3)``: ``det[p1-p0, p2-p0, p3-p0]``."""
    return triple(sub(p1, p0), sub(p2, p0), sub(p3, p0))


# Mean ratio (docs/spec.md §2.3): q = 3 det(S)^(2/3) / ||S||_F^2 with S = A W^{-1}.
# W^{-1} of the regular reference tet, upper triangular:
_S3 = math.sqrt(3.0)
_S6 = math.sqrt(6.0)
_WI01 = -1.0 / _S3
_WI02 = -1.0 / _S6
_WI11 = 2.0 / _S3
_WI12 = -1.0 / _S6
_WI22 = math.sqrt(1.5)
_DETW_INV = math.sqrt(2.0)  # 1 / det(W), det(W) = 1/sqrt(2)


@njit(**IJIT)
def tet_mean_ratio(p0, p1, p2, p3):
    """Mean ratio of one tet in ``[0, 1]``; 1 for the regular tet, 0 if ``det <= 0``."""
    a = sub(p1, p0)
    b = sub(p2, p0)
    c = sub(p3, p0)
    det_a = triple(a, b, c)
    zero = like(det_a, 0.0)
    if not det_a > zero:
        return det_a * zero  # NaN stays NaN
    # Columns of S = [a b c] W^{-1}: s0 = a, s1 = a w01 + b w11, s2 = a w02 + b w12 + c w22.
    s1 = add(scale(a, like(det_a, _WI01)), scale(b, like(det_a, _WI11)))
    s2 = add(
        add(scale(a, like(det_a, _WI02)), scale(b, like(det_a, _WI12))),
        scale(c, like(det_a, _WI22)),
    )
    frob2 = dot(a, a) + dot(s1, s1) + dot(s2, s2)
    det_s = det_a * like(det_a, _DETW_INV)
    c = cbrt(det_s)  # branch-free fdlibm cbrt: vectorizes, where libm's is a scalar call
    return like(det_a, 3.0) * c * c / frob2


@njit(**IJIT)
def _face_distance(c, q0, q1, q2):
    """Unsigned distance from point ``c`` to the plane through ``q0, q1, q2``."""
    nrm = cross(sub(q1, q0), sub(q2, q0))
    nn = norm(nrm)
    return abs(dot(sub(c, q0), nrm)) / nn


@njit(**IJIT)
def tet_energy(p0, p1, p2, p3):
    """``max_v |h(v, T)| / R(T)`` of one tet (paper Theorem 2.1, docs/spec.md §2.2).

    ``h(v, T)``: distance from the circumcenter to the plane of the facet
    opposite ``v``; ``R``: circumradius. Regular tet: 1/3. A degenerate tet
    (zero volume: circumcenter at infinity) gets the limit value 1.
    """
    a = sub(p1, p0)
    b = sub(p2, p0)
    c = sub(p3, p0)
    det_a = triple(a, b, c)
    one = like(det_a, 1.0)
    if det_a == 0.0:
        return det_a + one
    # Circumcentre relative to p0: (|a|^2 b×c + |b|^2 c×a + |c|^2 a×b) / (2 det).
    u = add(
        add(scale(cross(b, c), dot(a, a)), scale(cross(c, a), dot(b, b))),
        scale(cross(a, b), dot(c, c)),
    )
    cc = scale(u, like(det_a, 0.5) / det_a)
    radius = norm(cc)
    zero = scale(cc, like(det_a, 0.0))
    # Facets opposite p0, p1, p2, p3 (coordinates relative to p0).
    h = _face_distance(cc, a, b, c)
    h = max(h, _face_distance(cc, zero, b, c))
    h = max(h, _face_distance(cc, zero, a, c))
    h = max(h, _face_distance(cc, zero, a, b))
    r = h / radius
    if not r <= one:  # rounding on a nearly flat tet, or NaN from overflow
        return det_a * like(det_a, 0.0) + one  # NaN input stays NaN
    return r

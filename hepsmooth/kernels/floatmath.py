"""Float helpers that keep loops vectorizable: constants in the data's precision, ``cbrt``,
``acos``.

Two things stop LLVM from turning a loop over elements into SIMD code here:

* a float64 constant in float32 arithmetic: numba types every literal as float64, so
  ``x * 0.5`` with ``x`` float32 runs in float64 (half the lanes, two conversions).
  :func:`like` gives the constant the type of ``x`` at compile time.
* a call to libm: ``np.cbrt`` is a scalar call, and this numba's LLVM has no vector
  math library (SVML is not available from PyPI's llvmlite). :func:`cbrt` is fdlibm's
  algorithm (FreeBSD ``s_cbrt.c``) in branch-free arithmetic: within 1 ulp of libm's
  ``cbrt`` for every positive normal and subnormal float64 (measured on 3 × 10^6
  values from 1e-310 to 1e300; 8 % of them differ from libm by exactly 1 ulp).
  :func:`acos` is fdlibm's ``e_acos.c`` the same way (its three ranges share one rational
  approximation, selects pick the range): within 1 ulp of the correctly rounded value
  (tests/elements/test_blocks.py), 2x faster than libm's call on one lane and SIMD in
  Verdict's angle metrics (``kernels.metrics.verdict``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import intrinsic, overload

from .jit import IJIT


def like(x, value):
    """``value`` in the float type of ``x`` (float32 or float64), a compile-time cast."""
    return type(x)(value)


@overload(like, inline="always")
def _like(x, value):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        return lambda x, value: np.float32(value)
    return lambda x, value: np.float64(value)


def _bitcast(source, target):
    """An intrinsic reinterpreting the bits of a ``source`` scalar as a ``target`` one (an
    LLVM bitcast: free, and it vectorizes, where ``np.frexp`` & co. are library calls)."""

    @intrinsic
    def bitcast(typingctx, x):
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(target))

        return target(source), codegen

    return bitcast


_bits = _bitcast(types.float64, types.int64)
_from_bits = _bitcast(types.int64, types.float64)
_bits32 = _bitcast(types.float32, types.int32)
_from_bits32 = _bitcast(types.int32, types.float32)


# fdlibm's constants: B1 = (1023 - 1023/3 - 0.03306235651) * 2^20 puts the first guess's
# exponent at a third; P0..P4 refine it to 23 bits.
_B1 = 715094163
_P0 = 1.87595182427177009643
_P1 = -1.88497979543377169875
_P2 = 1.621429720105354466140
_P3 = -0.758397934778766047437
_P4 = 0.145996192886612446982
_TINY = 2.2250738585072014e-308  # smallest normal float64
_TWO54 = 18014398509481984.0  # subnormals are scaled by 2^54 first, the root by 2^-18
_TWO_M18 = 3.814697265625e-06


@njit(**IJIT)
def cbrt64(x):
    """Cube root of a float64 ``x >= 0`` (0 for ``x <= 0``; inf and NaN stay), branch-free;
    fdlibm's method."""
    small = x < _TINY
    xs = x * _TWO54 if small else x
    hi = np.int32(_bits(xs) >> 32)
    # 5-bit first guess: the high word divided by 3 (in float: int64 division does not
    # vectorize), then a polynomial to 23 bits, rounded away from zero to 22 bits ...
    t = _from_bits(np.int64(np.int32(hi * (1.0 / 3.0)) + _B1) << 32)
    r = (t * t) * (t / xs)
    t = t * ((_P0 + r * (_P1 + r * _P2)) + ((r * r) * r) * (_P3 + r * _P4))
    t = _from_bits((_bits(t) + 0x80000000) & -0x40000000)
    # ... and one Newton step in double precision (error < 0.67 ulp in fdlibm).
    s = t * t
    r = xs / s
    w = t + t
    r = (r - t) / (w + r)
    t = t + t * r
    t = t * _TWO_M18 if small else t
    t = t if x < math.inf else x  # inf and NaN stay
    return t if x > 0.0 else x * 0.0


_B1_32 = 709958130  # fdlibm's cbrtf: (127 - 127/3 - 0.03306235651) * 2^23
_F32 = np.float32
_LOW32, _HIGH32 = _F32(2.0**-90), _F32(2.0**90)  # scaled by 2^±96 into [2^-6, 2^6] ...
_UP32, _DOWN32 = _F32(2.0**96), _F32(2.0**-96)
_ROOT_UP32, _ROOT_DOWN32 = _F32(2.0**32), _F32(2.0**-32)  # ... and the root back by 2^∓32
_THIRD32 = _F32(1.0 / 3.0)


@njit(**IJIT)
def cbrt32(x):
    """Cube root of a float32 ``x >= 0`` (0 for ``x <= 0``) in float32 arithmetic (8 lanes
    where float64 has 4). Scaled by 2^±96 away from under- and overflow, fdlibm's first
    guess, two Halley steps ``t (2x + t^3) / (x + 2t^3)`` (5 → 15 → 45 bits), then one
    in correction form, ``t - t (t^3 - x) / (2 t^3 + x)``, whose rounding error is a third
    of ``t^3``'s: within 1 ulp of the correctly rounded root (measured on 2 × 10^6
    values from 1e-45 to 3.4e38)."""
    small, large = x < _LOW32, x > _HIGH32
    xs = x * _UP32 if small else x * _DOWN32 if large else x
    t = _from_bits32(np.int32(_F32(_bits32(xs)) * _THIRD32) + _B1_32)
    for _ in range(2):
        t3 = t * t * t
        t = t * ((xs + xs + t3) / (xs + t3 + t3))
    t3 = t * t * t
    t = t - t * ((t3 - xs) / (t3 + t3 + xs))
    t = t * _ROOT_DOWN32 if small else t * _ROOT_UP32 if large else t
    t = t if x < _F32(math.inf) else x  # inf and NaN stay
    return t if x > _F32(0.0) else x * _F32(0.0)


def cbrt(x):
    """Cube root of ``x >= 0`` in the precision of ``x`` (0 for ``x <= 0``); vectorizes."""
    return np.cbrt(max(x, 0.0))


@overload(cbrt, inline="always")
def _cbrt(x):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        return lambda x: cbrt32(x)
    return lambda x: cbrt64(x)


# fdlibm's e_acos.c: acos(x) = pi/2 - x - x^3 r(x^2) for |x| < 0.5, else from
# 2 asin(sqrt((1 -+ |x|) / 2)), r a rational approximation (error < 1 ulp in fdlibm).
_PI = 3.14159265358979311600e00
_PIO2_HI = 1.57079632679489655800e00
_PIO2_LO = 6.12323399573676603587e-17
_PS = (
    1.66666666666666657415e-01,
    -3.25565818622400915405e-01,
    2.01212532134862925881e-01,
    -4.00555345006794114027e-02,
    7.91534994289814532176e-04,
    3.47933107596021167570e-05,
)
_QS = (
    -2.40339491173441421878e00,
    2.02094576023350569471e00,
    -6.88283971605453293030e-01,
    7.70381505559019352791e-02,
)


@njit(**IJIT)
def acos64(x):
    """``acos`` of a float64 in branch-free arithmetic (vectorizes, where libm's is a scalar
    call): fdlibm's three ranges evaluated on one shared rational approximation, the range
    picked by selects. Within 1 ulp of libm's (NaN for ``|x| > 1`` and NaN)."""
    ax = abs(x)
    small = ax < 0.5
    z = x * x if small else (1.0 - ax) * 0.5
    p = z * (_PS[0] + z * (_PS[1] + z * (_PS[2] + z * (_PS[3] + z * (_PS[4] + z * _PS[5])))))
    q = 1.0 + z * (_QS[0] + z * (_QS[1] + z * (_QS[2] + z * _QS[3])))
    r = p / q
    s = math.sqrt(z)
    near = _PIO2_HI - (x - (_PIO2_LO - x * r))
    below = _PI - 2.0 * (s + (r * s - _PIO2_LO))
    df = _from_bits(_bits(s) & -0x100000000)  # s with its low 32 bits cleared
    c = (z - df * df) / (s + df)
    above = 2.0 * (df + (r * s + c))
    out = near if small else (below if x < 0.0 else above)
    return 0.0 if x == 1.0 else out


def acos(x):
    """``acos(x)`` in the precision of ``x`` (float32 through float64); vectorizes."""
    return math.acos(x)


@overload(acos, inline="always")
def _acos(x):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        return lambda x: np.float32(acos64(np.float64(x)))
    return lambda x: acos64(x)

"""Coercion of user input and clear errors (the API layer's gatekeeper).

Kernels never validate; everything that reaches them went through here.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from .families import FAMILIES, node_range

#: How the error messages describe an element of each family.
SHAPES = {"pyramid": "n+1", "bipyramid": "n+2"}
DESCRIPTIONS = {
    "pyramid": "an n-gonal pyramid: n base nodes and the apex",
    "bipyramid": "an n-gonal bipyramid: n base nodes, the top apex, the bottom apex",
}

FLOAT_TYPES = (np.float32, np.float64)


def _describe(a: Any) -> str:
    if isinstance(a, np.ndarray):
        return f"an array of shape {a.shape} and dtype {a.dtype}"
    return f"a {type(a).__name__}"


def as_float_array(a: Any, name: str) -> np.ndarray:
    """``a`` as a float32/float64 ndarray (not copied when already one).

    NumPy arrays must already be float32 or float64 (integer, bool, complex and
    object arrays are rejected rather than silently converted); nested
    lists/tuples of numbers become float64. A big-endian array (as meshio returns for
    legacy VTK files) is copied into the machine's byte order, same precision.
    """
    if isinstance(a, np.ndarray):
        if a.dtype.type not in FLOAT_TYPES:
            raise TypeError(
                f"{name} must be a float32 or float64 array, got dtype {a.dtype}; "
                f"convert it first, e.g. {name}.astype(np.float64)"
            )
        return a if a.dtype.isnative else a.astype(a.dtype.newbyteorder("="))
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{name} must be an array of coordinates (float32/float64), got {_describe(a)}"
        ) from exc
    return arr


def check_finite(a: np.ndarray, name: str) -> None:
    """Raise ``ValueError`` naming the first element with a NaN or infinite coordinate."""
    # A sum is finite when every term is, and costs no temporary array: only when it is
    # not (a non-finite value, or an overflow) are the values checked one by one.
    if a.size and not np.isfinite(a.sum()) and not np.isfinite(a).all():
        flat = ~np.isfinite(a.reshape(a.shape[0], -1)).all(axis=1) if a.ndim > 1 else None
        where = f" (first at element {int(np.argmax(flat))})" if flat is not None else ""
        raise ValueError(f"{name} contains NaN or infinite coordinates{where}; all must be finite")


def as_elements(
    H: Any,
    name: str = "H",
    nodes: int | None = None,
    finite: bool = True,
    family: str = "pyramid",
) -> tuple[np.ndarray, bool]:
    """Validate a batch of elements of the family ``family`` (docs/spec.md §1).

    Returns ``(X, single)``: ``X`` is C-contiguous with shape ``(N, k, 3)``
    (a view of the input when possible, never modified), ``single`` tells
    whether the input was one element of shape ``(k, 3)``. ``k = n + 1`` for
    ``family="pyramid"`` (4 .. 65 nodes), ``k = n + 2`` for ``family="bipyramid"``
    (5 .. 66 nodes).
    """
    as_choice(family, "family", FAMILIES)
    shape = SHAPES[family]
    X = as_float_array(H, name)
    if X.ndim not in (2, 3) or X.shape[-1] != 3:
        expected = (
            f"(N, {nodes}, 3) or ({nodes}, 3)" if nodes else f"(N, {shape}, 3) or ({shape}, 3)"
        )
        raise ValueError(f"{name} must have shape {expected}, got shape {X.shape}")
    single = X.ndim == 2
    if single:
        X = X[np.newaxis]
    m = X.shape[1]
    if nodes is not None and m != nodes:
        raise ValueError(f"{name} must have {nodes} nodes per element, got {m} (shape {X.shape})")
    lo, hi = node_range(family)
    if not lo <= m <= hi:
        raise ValueError(
            f"{name} must have between {lo} and {hi} nodes per element "
            f"({DESCRIPTIONS[family]}; family={family!r}: shape (N, {shape}, 3)), "
            f"got {m} (shape {X.shape})"
        )
    X = np.ascontiguousarray(X)
    if finite:
        check_finite(X, name)
    return X, single


def as_choice(value: Any, name: str, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        options = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {options}, got {value!r}")
    return value


def as_nonnegative(value: Any, name: str) -> float:
    """A finite real number ``>= 0`` (e.g. the scaling factor σ)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {_describe(value)}")
    v = float(value)
    if not np.isfinite(v) or v < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def as_count(value: Any, name: str) -> int:
    """A non-negative integer (e.g. an iteration limit)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= 0, got {_describe(value)}")
    if value < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)


def as_fraction(value: Any, name: str) -> float:
    """A number in ``(0, 1]`` (e.g. the relaxation factor ρ)."""
    v = as_nonnegative(value, name)
    if not 0.0 < v <= 1.0:
        raise ValueError(f"{name} must be in (0, 1], got {value!r}")
    return v


def as_out(out: Any, shape: tuple[int, ...], dtype: np.dtype, name: str = "out") -> np.ndarray:
    """A preallocated output array: writeable, C-contiguous, exact shape and dtype."""
    if out is None:
        return np.empty(shape, dtype=dtype)
    if not isinstance(out, np.ndarray):
        raise TypeError(f"{name} must be a NumPy array or None, got {_describe(out)}")
    if not out.dtype.isnative:
        raise ValueError(f"{name} must be in the machine's byte order, got dtype {out.dtype.str}")
    if out.shape != shape or out.dtype != dtype:
        raise ValueError(
            f"{name} must have shape {shape} and dtype {dtype}, "
            f"got shape {out.shape} and dtype {out.dtype}"
        )
    if not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError(f"{name} must be a writeable C-contiguous array")
    return out

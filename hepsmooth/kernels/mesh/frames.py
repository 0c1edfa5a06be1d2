"""Target frames of the mesh passes (docs/spec.md §4.11): a cell into its target's frame and back.

Cell ``c`` with target map ``W_c`` (``Frames``) is measured and transformed at
``y_j = W_c^{-1} (x_j - x_0)``, ``x_0`` its first node (a cell-local origin keeps the
mapped coordinates at the cell's scale), and the transformed nodes come back as
``x_0 + W_c y``. An affine map commutes with the GETMe step's centroid, scaling and
relaxation, so only the size the step aims at changes: the target's mean edge length,
1 in its frame (``size_goal``), instead of the cell's own. Without rows (``NO_FRAMES``)
every helper here returns at once and the passes keep their arithmetic bit for bit.
"""

from __future__ import annotations

from numba import njit

from ..geometry import JIT

INLINE = dict(JIT, inline="always")


@njit(**INLINE)
def active(FR) -> bool:
    """Whether ``FR`` holds target maps (not ``NO_FRAMES``)."""
    return FR.inverse.shape[0] > 0


@njit(**INLINE)
def size_goal(FR) -> float:
    """The mean edge length a GETMe step aims at in the frame: 1 (the target's) with targets,
    0 (keep the cell's own, docs/spec.md §4 step 1) without."""
    return 1.0 if FR.inverse.shape[0] > 0 else 0.0


@njit(**INLINE)
def _apply(M, c, x, y, z):
    return (
        M[c, 0, 0] * x + M[c, 0, 1] * y + M[c, 0, 2] * z,
        M[c, 1, 0] * x + M[c, 1, 1] * y + M[c, 1, 2] * z,
        M[c, 2, 0] * x + M[c, 2, 1] * y + M[c, 2, 2] * z,
    )


@njit(**JIT)
def to_frame(ext, k, FR, c):
    """The ``k`` real nodes loaded in ``ext[0, :k]`` of cell ``c`` into its frame (in place)."""
    if FR.inverse.shape[0] == 0:
        return
    ox, oy, oz = ext[0, 0, 0], ext[0, 0, 1], ext[0, 0, 2]
    for j in range(k):
        y = _apply(FR.inverse, c, ext[0, j, 0] - ox, ext[0, j, 1] - oy, ext[0, j, 2] - oz)
        ext[0, j, 0] = y[0]
        ext[0, j, 1] = y[1]
        ext[0, j, 2] = y[2]


@njit(**JIT)
def from_frame(out, k, FR, c, P, origin):
    """The ``k`` transformed nodes ``out[0, :k]`` of cell ``c`` back from its frame (in place);
    ``origin``: the cell's first node (its index into ``P``)."""
    if FR.inverse.shape[0] == 0:
        return
    ox, oy, oz = P[origin, 0], P[origin, 1], P[origin, 2]
    for j in range(k):
        x = _apply(FR.forward, c, out[0, j, 0], out[0, j, 1], out[0, j, 2])
        out[0, j, 0] = ox + x[0]
        out[0, j, 1] = oy + x[1]
        out[0, j, 2] = oz + x[2]


@njit(**JIT)
def rows_to_frame(rows, k, FR, first, m):
    """``to_frame`` of every lane of a block (``kernels.blocks``: lane ``i`` is cell
    ``first + i``, node ``j`` in rows ``3 j .. 3 j + 2``)."""
    if FR.inverse.shape[0] == 0:
        return
    for i in range(m):
        c = first + i
        ox, oy, oz = rows[0, i], rows[1, i], rows[2, i]
        for j in range(k):
            r = 3 * j
            y = _apply(FR.inverse, c, rows[r, i] - ox, rows[r + 1, i] - oy, rows[r + 2, i] - oz)
            rows[r, i] = y[0]
            rows[r + 1, i] = y[1]
            rows[r + 2, i] = y[2]


@njit(**JIT)
def rows_from_frame(new, k, FR, first, m, P, cptr, cnodes):
    """``from_frame`` of every lane of a block (the origins read from ``P``)."""
    if FR.inverse.shape[0] == 0:
        return
    for i in range(m):
        c = first + i
        o = cnodes[cptr[c]]
        ox, oy, oz = P[o, 0], P[o, 1], P[o, 2]
        for j in range(k):
            r = 3 * j
            x = _apply(FR.forward, c, new[r, i], new[r + 1, i], new[r + 2, i])
            new[r, i] = ox + x[0]
            new[r + 1, i] = oy + x[1]
            new[r + 2, i] = oz + x[2]

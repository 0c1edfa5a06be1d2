"""Dispatch over cell types at run time, generated from the number of type tables.

A pass that visits cells of any type (the invalid-cell reset, the smart Laplacian,
GETMe sequential) calls ``quality_any(t, ext, TABS)`` for the run-time type index
``t``; that call must reach ``quality(ext, TABS[t])`` with ``TABS[t]``'s tables as
compile-time constants. :func:`by_type` generates the if-chain ``if t == 0: ...
elif t == 1: ...`` for however many tables ``TABS`` holds, as a numba overload
inlined into the caller, so a new cell type needs no new code here. Measured on a
toy pass: ``literal_unroll`` over the tables ran 4-6x slower than the chain, and
numba-level inlining made sequential steps 1.9x faster (18 -> 9.6 µs) than a call.
"""

from __future__ import annotations

from numba import njit, types
from numba.extending import overload

from ..geometry import JIT
from . import polygons, polyhedra
from .cell import load_real, quality, transform
from .frames import to_frame


def _chain(helper, n: int, args: str):
    """``impl(t, <args>, TABS)`` returning ``helper(<args>, TABS[t])`` for ``t < n``."""
    lines = [f"def impl(t, {args}, TABS):"]
    for i in range(n - 1):
        lines.append(f"    if t == {i}:\n        return helper({args}, TABS[{i}])")
    lines.append(f"    return helper({args}, TABS[{n - 1}])")
    namespace = {"helper": helper}
    exec("\n".join(lines), namespace)  # generated from the table count, not user input
    return namespace["impl"]


def by_type(helper, args: str, name: str):
    """A function ``name(t, <args>, TABS)`` for numba kernels: ``helper(<args>, TABS[t])``.

    ``args``: the helper's arguments before its table, as source (``"ext"``). Callable
    only from inside numba kernels, where it is inlined.
    """
    namespace = {"chain": _chain, "helper": helper, "n_args": args}
    exec(
        f"def {name}(t, {args}, TABS):\n"
        "    raise NotImplementedError('only callable inside numba kernels')\n"
        f"def typer(t, {args}, TABS):\n"
        "    return chain(helper, len(TABS), n_args)\n",
        namespace,
    )
    stub = namespace[name]
    stub.__module__ = __name__
    overload(stub, inline="always")(namespace["typer"])
    return stub


#: ``quality(ext, TABS[t])``: ``(normalized quality, valid)`` of an extended element.
quality_any = by_type(quality, "ext", "quality_any")
#: ``transform(ext, sigma, relaxation, goal, out, TABS[t])`` (docs/spec.md §4 step 1).
transform_any = by_type(transform, "ext, sigma, relaxation, goal, out", "transform_any")


INLINE = dict(JIT, inline="always")

# ``POLY`` is ``None`` in a mesh without general polyhedra: the overloads below then leave
# the polyhedron branch out of the compiled pass (about a second and a half of compile).


def poly_sizes(POLY):
    """``(largest extended element, most real nodes)`` of the general polyhedra, ``(0, 0)``
    without them. Callable only inside numba kernels."""
    raise NotImplementedError("only callable inside numba kernels")


@overload(poly_sizes, inline="always")
def _poly_sizes(POLY):
    if isinstance(POLY, types.NoneType):
        return lambda POLY: (0, 0)
    return lambda POLY: (POLY.ext_size, POLY.max_nodes)


def quality_of(t, c, k, ext, TABS, POLY):
    """``(normalized quality, valid)`` of cell ``c`` of type ``t`` with ``k`` real nodes loaded in
    ``ext``: a table type's (``quality_any``), or a general polyhedron's (type ``len(TABS)``,
    tables ``POLY``, ``kernels.mesh.polyhedra``). Callable only inside numba kernels."""
    raise NotImplementedError("only callable inside numba kernels")


@overload(quality_of, inline="always")
def _quality_of(t, c, k, ext, TABS, POLY):
    if isinstance(POLY, types.NoneType):
        return lambda t, c, k, ext, TABS, POLY: quality_any(t, ext, TABS)
    if polygons.is_polygon_tables(POLY):

        def polygon(t, c, k, ext, TABS, POLY):
            if t == len(TABS):
                return polygons.quality(ext, c - POLY.first_cell, k, POLY)
            return quality_any(t, ext, TABS)

        return polygon

    def impl(t, c, k, ext, TABS, POLY):
        if t == len(TABS):
            return polyhedra.quality(ext, c - POLY.first_cell, k, POLY)
        return quality_any(t, ext, TABS)

    return impl


def transform_of(t, c, k, ext, sigma, relaxation, goal, out, TABS, POLY):
    """docs/spec.md §4 step 1 of cell ``c`` (as ``quality_of``) into ``out[0, :k]``, scaled to
    the mean edge length ``goal`` (``frames.size_goal``). Callable only inside numba
    kernels."""
    raise NotImplementedError("only callable inside numba kernels")


@overload(transform_of, inline="always")
def _transform_of(t, c, k, ext, sigma, relaxation, goal, out, TABS, POLY):
    if isinstance(POLY, types.NoneType):

        def tables_only(t, c, k, ext, sigma, relaxation, goal, out, TABS, POLY):
            transform_any(t, ext, sigma, relaxation, goal, out, TABS)

        return tables_only
    family = polygons if polygons.is_polygon_tables(POLY) else polyhedra

    def impl(t, c, k, ext, sigma, relaxation, goal, out, TABS, POLY):
        if t == len(TABS):
            p = c - POLY.first_cell
            family.transform(ext, p, k, sigma, relaxation, goal, out, POLY)
        else:
            transform_any(t, ext, sigma, relaxation, goal, out, TABS)

    return impl


@njit(**INLINE)
def cell_quality(P, cptr, cnodes, ctype, c, ext, FR, TABS, POLY):
    """``(normalized quality, valid)`` of cell ``c`` at node positions ``P``, against its
    target (``FR``, ``kernels.mesh.frames``)."""
    k = load_real(P, cptr, cnodes, c, ext)
    to_frame(ext, k, FR, c)
    return quality_of(ctype[c], c, k, ext, TABS, POLY)

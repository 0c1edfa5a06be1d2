"""Mesh objects of other libraries (meshio, pyvista/VTK) accepted by the mesh API.

The converters live in the I/O layer, which registers them here when ``hepsmooth.io`` is
imported (``import hepsmooth`` does): the mesh layer never imports the I/O layer.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ..errors import InputError, InputTypeError
from .model import Mesh


class Converter(NamedTuple):
    """``accepts(obj)``: is ``obj`` this kind; ``to_mesh(obj)``; ``back(mesh, original)``:
    a new object of the original's kind holding ``mesh``."""

    name: str
    accepts: Callable[[Any], bool]
    to_mesh: Callable[[Any], Mesh]
    back: Callable[[Mesh, Any], Any]


_CONVERTERS: list[Converter] = []


def register_converter(converter: Converter) -> None:
    """Accept another library's mesh objects wherever the mesh API takes a ``Mesh``."""
    _CONVERTERS.append(converter)


def as_mesh(obj: Any) -> tuple[Mesh, Callable[[Mesh], Any]]:
    """``(Mesh, back)``: ``obj`` as a :class:`Mesh`, and how to give a result back in its kind."""
    if isinstance(obj, Mesh):
        return obj, lambda mesh: mesh
    for c in _CONVERTERS:
        if c.accepts(obj):
            return c.to_mesh(obj), lambda mesh, c=c: c.back(mesh, obj)
    kinds = ", ".join(["a hepsmooth Mesh", *(c.name for c in _CONVERTERS)])
    kind = f"{type(obj).__module__}.{type(obj).__name__}"
    raise InputTypeError(f"mesh must be {kinds}; got {kind}")


def check_mesh(mesh: Any) -> Mesh:
    """``mesh`` as a :class:`Mesh` (meshio and VTK meshes converted) with finite
    coordinates, else a clear error."""
    mesh, _ = as_mesh(mesh)
    if not np.isfinite(mesh.points).all():
        bad = np.flatnonzero(~np.isfinite(mesh.points).all(axis=1))
        points = "1 point" if len(bad) == 1 else f"{len(bad)} points"
        raise InputError(f"mesh has {points} with non-finite coordinates (NaN or inf): {bad[:5]}")
    return mesh

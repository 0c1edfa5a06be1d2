"""Mesh objects of other libraries (meshio, pyvista/VTK) accepted by the mesh API.

The converters live in the I/O layer, which registers them here when ``hepsmooth.io`` is
imported (``import hepsmooth`` does): the mesh layer never imports the I/O layer.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from ..errors import InputTypeError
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

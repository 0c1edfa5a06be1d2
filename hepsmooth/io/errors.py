"""The error raised for unreadable or unwritable mesh files."""

from __future__ import annotations

from ..errors import InputError


class MeshFileError(InputError):
    """A mesh file is corrupt, of the wrong kind, or cannot hold the mesh.

    An :class:`~hepsmooth.errors.InputError`, hence a ``ValueError``, so callers that
    catch bad input generally also catch this. The message is one line and names the path.

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> import hepsmooth as hs
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = os.path.join(folder, "mesh.msh")
    ...     try:
    ...         hs.write(path, hs.honeycomb(1, 1, 1))  # gmsh files hold no polyhedra
    ...     except hs.MeshFileError as error:
    ...         print(str(error).replace(folder, "..."))
    ...     print(os.listdir(folder))  # and no file was left
    cannot write .../mesh.msh: its format cannot store heptahedron cells; use ...
    []
    """

"""The error raised for unreadable or unwritable mesh files."""

from __future__ import annotations

from ..errors import InputError


class MeshFileError(InputError):
    """A mesh file is corrupt, of the wrong kind, or cannot hold the mesh.

    An :class:`~hepsmooth.errors.InputError`, hence a ``ValueError``, so callers that
    catch bad input generally also catch this.
    """

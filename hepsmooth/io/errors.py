"""The error raised for unreadable or unwritable mesh files."""

from __future__ import annotations


class MeshFileError(ValueError):
    """A mesh file is corrupt, of the wrong kind, or cannot hold the mesh.

    A ``ValueError``, so callers that catch bad input generally also catch this.
    """
